//! Input mutations: byte flips, interesting values, inserts, deletions,
//! splices with another corpus entry, and tokens that TOML and the loaders
//! treat specially.
use fastrand::Rng;

/// Tokens worth inserting into text inputs.
const TOKENS: [&[u8]; 18] = [
    b"1e300",
    b"-1e300",
    b"nan",
    b"inf",
    b"-inf",
    b"-0.0",
    b"0",
    b"1e-320",
    b"[[base]]",
    b"[[joint]]",
    b"[envelope]",
    b"\"",
    b"=",
    b"\n",
    b",",
    b"[",
    b"]",
    b"name = \"bbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbb\"",
];
/// Bytes worth writing into binary payloads.
const BYTES: [u8; 8] = [0, 1, 2, 0x7f, 0x80, 0xfe, 0xff, 0x10];

/// One to four mutations of `input`, `other` a second corpus entry to splice from.
pub fn mutate(rng: &mut Rng, input: &[u8], other: &[u8]) -> Vec<u8> {
    let mut out = input.to_vec();
    for _ in 0..rng.usize(1..=4) {
        match rng.u8(0..6) {
            0 if !out.is_empty() => {
                let i = rng.usize(..out.len());
                out[i] ^= 1 << rng.u8(0..8);
            }
            1 if !out.is_empty() => {
                let i = rng.usize(..out.len());
                out[i] = BYTES[rng.usize(..BYTES.len())];
            }
            2 => {
                let at = rng.usize(..=out.len());
                let token = TOKENS[rng.usize(..TOKENS.len())];
                out.splice(at..at, token.iter().copied());
            }
            3 if !out.is_empty() => {
                let start = rng.usize(..out.len());
                let end = (start + rng.usize(1..=16)).min(out.len());
                out.drain(start..end);
            }
            4 if !other.is_empty() => {
                let start = rng.usize(..other.len());
                let end = (start + rng.usize(1..=64)).min(other.len());
                let at = rng.usize(..=out.len());
                out.splice(at..at, other[start..end].iter().copied());
            }
            _ => {
                // A run of one random 8-byte value: a float or integer field.
                let at = rng.usize(..=out.len());
                let value = match rng.u8(0..4) {
                    0 => f64::NAN.to_le_bytes(),
                    1 => f64::INFINITY.to_le_bytes(),
                    2 => 1e300f64.to_le_bytes(),
                    _ => rng.u64(..).to_le_bytes(),
                };
                let end = (at + 8).min(out.len());
                out.splice(at..end, value);
            }
        }
    }
    out.truncate(1 << 16);
    out
}
