//! Encoder counts and joint radians: the one conversion both the master and
//! the simulated drives use.
//!
//! A joint's position is counted on the motor side: `counts_per_motor_rev`
//! per motor turn, `gear_ratio` motor turns per joint turn. The joint's zero
//! is set by calibration: an absolute encoder reads some count at the pose
//! the setup says the arm is in, and [`JointEncoder::calibrated`] fixes the
//! offset so that count reads as that angle. Positions are thereby quantised
//! to one count, as on the real arm.
use std::f64::consts::TAU;

/// Resolution of a joint's position measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderScale {
    /// Counts per motor revolution (a 19-bit encoder: 524 288).
    pub counts_per_motor_rev: u32,
    /// Motor revolutions per joint revolution (a harmonic drive: 100).
    pub gear_ratio: u32,
}

impl EncoderScale {
    /// The stub's encoder: 19 bits on the motor, 100:1 gear, so one count is
    /// 2π / 52 428 800 rad (1.2e-7 rad) and INT32 holds ±40 joint turns.
    pub const STUB: EncoderScale = EncoderScale {
        counts_per_motor_rev: 1 << 19,
        gear_ratio: 100,
    };

    /// Counts per joint revolution.
    pub fn counts_per_joint_rev(&self) -> f64 {
        f64::from(self.counts_per_motor_rev) * f64::from(self.gear_ratio)
    }

    /// Radians of joint motion per count.
    pub fn rad_per_count(&self) -> f64 {
        TAU / self.counts_per_joint_rev()
    }

    /// A joint velocity in counts per second, rounded down: a speed limit in
    /// counts never exceeds the limit in radians.
    pub fn counts_per_s_floor(&self, rad_per_s: f64) -> i64 {
        (rad_per_s / self.rad_per_count()).floor() as i64
    }
}

/// One joint's encoder with its calibrated zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointEncoder {
    /// The resolution.
    pub scale: EncoderScale,
    /// The angle of count 0 (rad).
    pub offset_rad: f64,
}

impl JointEncoder {
    /// An encoder calibrated so that `counts` reads as `angle_rad`.
    pub fn calibrated(scale: EncoderScale, counts: i32, angle_rad: f64) -> JointEncoder {
        JointEncoder {
            scale,
            offset_rad: angle_rad - f64::from(counts) * scale.rad_per_count(),
        }
    }

    /// The count nearest to `angle_rad` (saturating at the INT32 range).
    pub fn to_counts(&self, angle_rad: f64) -> i32 {
        let counts = ((angle_rad - self.offset_rad) / self.scale.rad_per_count()).round();
        counts.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }

    /// The angle `counts` stands for (rad).
    pub fn to_rad(&self, counts: i32) -> f64 {
        f64::from(counts) * self.scale.rad_per_count() + self.offset_rad
    }

    /// A velocity in counts per second as rad/s.
    pub fn velocity_to_rad_per_s(&self, counts_per_s: i32) -> f64 {
        f64::from(counts_per_s) * self.scale.rad_per_count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_stays_within_one_count_over_the_joint_range() {
        let encoder = JointEncoder::calibrated(EncoderScale::STUB, 12_345, 0.3);
        let count = EncoderScale::STUB.rad_per_count();
        let mut angle = -4.71;
        let mut worst: f64 = 0.0;
        while angle <= 4.71 {
            let back = encoder.to_rad(encoder.to_counts(angle));
            worst = worst.max((back - angle).abs());
            angle += 0.000_123_7;
        }
        assert!(
            worst <= count,
            "round trip off by {worst} rad, one count is {count}"
        );
        assert!(
            worst > 0.0,
            "positions between counts are quantised, not kept exactly"
        );
    }

    #[test]
    fn the_calibration_count_reads_exactly_as_its_angle() {
        let encoder = JointEncoder::calibrated(EncoderScale::STUB, -7_000_001, 1.234_567_891);
        assert!((encoder.to_rad(-7_000_001) - 1.234_567_891).abs() < 1e-12);
        assert_eq!(encoder.to_counts(1.234_567_891), -7_000_001);
    }

    #[test]
    fn a_speed_limit_in_counts_never_exceeds_the_limit_in_radians() {
        let scale = EncoderScale::STUB;
        for limit in [0.1, 1.0, 2.345, 3.0] {
            let counts = scale.counts_per_s_floor(limit);
            assert!(counts as f64 * scale.rad_per_count() <= limit);
            assert!((counts + 1) as f64 * scale.rad_per_count() > limit);
        }
    }
}
