//! The search's random numbers: splitmix64, seeded from the request. Written
//! here rather than taken from `rand`: eight lines, no dependency for the
//! planner, and the sequence is fixed by this file alone (a crate update
//! cannot change which path a request gets).
use inchworm_kinematics::{JointLimits, JointVector, JOINTS};

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix(u64);

impl SplitMix {
    /// A generator seeded from every bit of `words`.
    pub fn from_words(words: impl IntoIterator<Item = u64>) -> SplitMix {
        let mut rng = SplitMix(0x243F_6A88_85A3_08D3);
        for w in words {
            rng.0 ^= w;
            rng.next_u64();
        }
        rng
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }

    /// A joint vector uniform within `limits`.
    pub fn joints(&mut self, limits: &[JointLimits; JOINTS]) -> JointVector {
        JointVector::from_fn(|j, _| limits[j].min + (limits[j].max - limits[j].min) * self.unit())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_words_give_the_same_numbers_and_others_differ() {
        let a: Vec<u64> = {
            let mut r = SplitMix::from_words([1, 2, 3]);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = SplitMix::from_words([1, 2, 3]);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let c: Vec<u64> = {
            let mut r = SplitMix::from_words([1, 2, 4]);
            (0..4).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mut r = SplitMix::from_words([9]);
        assert!((0..1000).all(|_| (0.0..1.0).contains(&r.unit())));
    }
}
