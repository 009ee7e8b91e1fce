//! `sin_cos` and `atan2` for joint angles, inlined where they are used.
//!
//! `sin_cos`: a branch-free polynomial kernel with a three-part reduction by
//! pi/2, a few times cheaper than the C library's `sincos` and within about
//! one unit in the last place of it. FK calls it once a joint, and so does
//! the closed-form IK's check of every branch. Angles of magnitude above
//! `FAST_RANGE` (never a joint angle within limits), NaN and infinities go
//! to the standard library.
//!
//! `atan2`: a table of `atan(k / 8)` and a short odd series, within two units
//! in the last place of the C library's. The closed-form IK takes two dozen
//! arc tangents a call; the C library's is a call that costs about as much
//! as the rest of the solve, and spills every live register around it.
//! Zeros, infinities and NaN go to the standard library.

/// `pi / 2 = PIO2_1 + PIO2_2 + PIO2_3` to about 2^-120: the first two parts
/// have 33 significant bits, so `k * PIO2_1` and `k * PIO2_2` are exact for
/// `|k| < 2^20`.
const PIO2_1: f64 = 1.570_796_326_734_125_6; // 0x1.921fb544p+0
const PIO2_2: f64 = 6.077_100_506_303_966e-11; // 0x1.0b4611a6p-34
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21; // 0x1.3198a2e037073p-69

/// Adding and subtracting `1.5 * 2^52` rounds to the nearest integer (ties
/// to even) for magnitudes below `2^51`, and leaves that integer in the low
/// bits of the sum.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// Largest |x| taken by the kernel (`|k| < 2^17`).
const FAST_RANGE: f64 = 1.0e5;

/// Taylor coefficients `(-1)^n / (2n + 1)!` and `(-1)^n / (2n)!`. On the
/// reduced interval `|r| <= pi / 4` the first omitted terms are below
/// `1e-19` (sine, `r^19 / 19!`) and `3e-18` (cosine, `r^18 / 18!`).
const S: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
const C: [f64; 8] = [
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `(sin x, cos x)`.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > FAST_RANGE || x.is_nan() {
        return x.sin_cos();
    }
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUNDER;
    let k = shifted - ROUNDER;
    let quadrant = shifted.to_bits() & 3;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let z = r * r;
    let sine_poly = S[0]
        + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * (S[5] + z * (S[6] + z * S[7]))))));
    let cosine_poly = C[0]
        + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * (C[5] + z * (C[6] + z * C[7]))))));
    let s = r + r * z * sine_poly;
    let c = 1.0 + z * cosine_poly;
    // By quadrant: (s, c), (c, -s), (-s, -c), (-c, s); by table rather than
    // by branches, which random joint angles would mispredict.
    let [ss, sc, cs, cc] = QUADRANTS[quadrant as usize];
    (ss * s + sc * c, cs * s + cc * c)
}

/// Per quadrant, the coefficients of `s` and `c` in the sine and the cosine.
const QUADRANTS: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 1.0],
    [0.0, 1.0, -1.0, 0.0],
    [-1.0, 0.0, 0.0, -1.0],
    [0.0, -1.0, 1.0, 0.0],
];

/// `atan(k / 8)` for `k = 0..=8`, rounded (`ATAN_EIGHTHS`), and what the
/// rounding left (`ATAN_EIGHTHS_LO`), from a 200-bit evaluation.
const ATAN_EIGHTHS: [f64; 9] = [
    0.0,
    0.124_354_994_546_761_44,
    0.244_978_663_126_864_14,
    0.358_770_670_270_572_25,
    0.463_647_609_000_806_1,
    0.558_599_315_343_562_4,
    0.643_501_108_793_284_4,
    0.718_829_999_621_624_5,
    std::f64::consts::FRAC_PI_4,
];
const ATAN_EIGHTHS_LO: [f64; 9] = [
    0.0,
    -3.125_324_142_453_938_3e-18,
    1.069_875_561_873_445_1e-17,
    -2.462_381_558_263_863_5e-17,
    2.269_877_745_296_168_7e-17,
    -5.455_630_548_591_626_4e-18,
    1.583_478_505_144_428_6e-17,
    -2.147_838_844_445_698_3e-17,
    3.061_616_997_868_383e-17,
];

/// `atan2(y, x)` in `[-pi, pi]`, as `f64::atan2`, within two units in the
/// last place of it (and of the result's magnitude for tiny results).
///
/// The ratio `t = min / max` of `|x|` and `|y|` is in `[0, 1]`; with `c` the
/// nearest eighth, `atan t = atan c + atan r`, `r = (t - c) / (1 + t c)`,
/// `|r| <= 1/16`, where the series to `r^13` leaves less than `1e-18` of
/// `atan r`. The octant is restored without branches (random angles would
/// mispredict them).
#[inline]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (n, d) = if steep { (ax, ay) } else { (ay, ax) };
    let t = n / d;
    // Both zero, an infinity or a NaN (which makes `t` NaN or `d` infinite).
    if !(t <= 1.0 && d < f64::INFINITY) {
        return y.atan2(x);
    }
    let shifted = t * 8.0 + ROUNDER;
    let eighths = shifted - ROUNDER;
    let k = ((shifted.to_bits() & 15) as usize).min(8);
    let c = eighths * 0.125;
    let r = (n - c * d) / (d + c * n);
    let z = r * r;
    let series = z
        * (-1.0 / 3.0
            + z * (1.0 / 5.0
                + z * (-1.0 / 7.0 + z * (1.0 / 9.0 + z * (-1.0 / 11.0 + z * (1.0 / 13.0))))));
    let first_octant = ATAN_EIGHTHS[k] + (ATAN_EIGHTHS_LO[k] + (r + r * series));
    // Steep: pi/2 - angle; x negative: pi - angle; then the sign of y.
    let steep = f64::from(u8::from(steep));
    let quadrant = steep * std::f64::consts::FRAC_PI_2 + (1.0 - 2.0 * steep) * first_octant;
    let left = f64::from(u8::from(x.is_sign_negative()));
    let half = left * std::f64::consts::PI + (1.0 - 2.0 * left) * quadrant;
    half.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(x: f64) {
        let (s, c) = sin_cos(x);
        let (es, ec) = x.sin_cos();
        // One unit in the last place of a value of magnitude <= 1 is <= 2.2e-16.
        assert!((s - es).abs() <= 2.3e-16, "sin {x:e}: {s:e} vs {es:e}");
        assert!((c - ec).abs() <= 2.3e-16, "cos {x:e}: {c:e} vs {ec:e}");
    }

    #[test]
    fn agrees_with_the_standard_library_over_joint_angles() {
        let mut x = -20.0;
        while x <= 20.0 {
            check(x);
            x += 1.3e-4;
        }
        for k in -40..=40 {
            let quarter = f64::from(k) * std::f64::consts::FRAC_PI_2;
            for offset in [
                0.0,
                1e-300,
                1e-17,
                1e-12,
                1e-6,
                0.785,
                std::f64::consts::FRAC_PI_4,
            ] {
                check(quarter + offset);
                check(quarter - offset);
            }
        }
    }

    #[test]
    fn agrees_far_out_and_hands_the_rest_to_the_standard_library() {
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
            check((2.0 * unit - 1.0) * FAST_RANGE);
            check((2.0 * unit - 1.0) * 4.0);
        }
        for x in [0.0, -0.0, 1e-310, FAST_RANGE, -FAST_RANGE, 1e6, -3e9, 1e300] {
            check(x);
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }
    fn check_atan2(y: f64, x: f64) {
        let (fast, std) = (atan2(y, x), y.atan2(x));
        if std.is_nan() {
            assert!(fast.is_nan(), "atan2({y:e}, {x:e}) = {fast:e}, std NaN");
            return;
        }
        // Two units in the last place of the result, or of pi for results
        // near it, and the same sign (zeros included).
        let ulp = f64::EPSILON * std.abs().max(f64::MIN_POSITIVE);
        assert!(
            (fast - std).abs() <= 2.0 * ulp,
            "atan2({y:e}, {x:e}): {fast:e} vs {std:e}"
        );
        assert_eq!(
            fast.is_sign_negative(),
            std.is_sign_negative(),
            "atan2({y:e}, {x:e})"
        );
    }

    #[test]
    fn the_eighths_table_is_the_standard_librarys_atan() {
        for (k, (hi, lo)) in ATAN_EIGHTHS.iter().zip(ATAN_EIGHTHS_LO).enumerate() {
            let exact = (k as f64 / 8.0).atan();
            assert_eq!(*hi, exact, "atan({k}/8)");
            // What rounding left is below half a unit in the last place.
            assert!(lo.abs() <= 0.5 * f64::EPSILON * hi.abs(), "{k}: {lo:e}");
        }
    }

    #[test]
    fn atan2_agrees_with_the_standard_library_in_every_octant_and_at_the_edges() {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut unit = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..400_000 {
            let y = (2.0 * unit() - 1.0) * 10f64.powf(8.0 * unit() - 4.0);
            let x = (2.0 * unit() - 1.0) * 10f64.powf(8.0 * unit() - 4.0);
            check_atan2(y, x);
            // Near the table's knots and the octant borders.
            let knot = (unit() * 8.0).round() / 8.0 + (unit() - 0.5) * 1e-9;
            check_atan2(knot, 1.0);
            check_atan2(-1.0, -knot);
        }
        let edges = [
            0.0,
            -0.0,
            1e-310,
            -1e-310,
            1.0,
            -1.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for y in edges {
            for x in edges {
                check_atan2(y, x);
            }
        }
    }
}
