//! The transfer: a joint path from the end of the retreat to the
//! pre-approach pose, as up to three quintic segments at rest at their joins
//! (direct, or through raised postures when the direct one comes too close
//! to a solid). Fixed size, evaluated on the loop without allocation.
use inchworm_kinematics::{JointLimits, JointQuintic, JointState, JointVector, JOINTS};

/// Most segments a transfer has.
pub const MAX_TRANSFER_SEGMENTS: usize = 3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferPath {
    segments: [JointQuintic; MAX_TRANSFER_SEGMENTS],
    len: usize,
}

impl TransferPath {
    /// Through `points` in order (2 to `MAX_TRANSFER_SEGMENTS + 1` of them),
    /// each segment the shortest quintic within `fraction` of the limits,
    /// at rest at every point.
    pub fn through(
        points: &[JointVector],
        limits: &[JointLimits; JOINTS],
        fraction: f64,
    ) -> TransferPath {
        assert!(
            (2..=MAX_TRANSFER_SEGMENTS + 1).contains(&points.len()),
            "a transfer has 1 to {MAX_TRANSFER_SEGMENTS} segments"
        );
        let rest = JointState::at_rest(points[0]);
        let mut segments = [JointQuintic::with_duration(&rest, &rest, 0.0); MAX_TRANSFER_SEGMENTS];
        for (slot, pair) in segments.iter_mut().zip(points.windows(2)) {
            *slot = JointQuintic::shortest(
                &JointState::at_rest(pair[0]),
                &JointState::at_rest(pair[1]),
                limits,
                fraction,
            );
        }
        TransferPath {
            segments,
            len: points.len() - 1,
        }
    }

    pub fn segments(&self) -> &[JointQuintic] {
        &self.segments[..self.len]
    }

    pub fn duration(&self) -> f64 {
        self.segments().iter().map(|s| s.duration).sum()
    }

    /// State at `t` (clamped to the path). No allocation.
    pub fn eval(&self, t: f64) -> JointState {
        let mut start = 0.0;
        for s in self.segments() {
            if t < start + s.duration {
                return s.eval(t - start);
            }
            start += s.duration;
        }
        let last = &self.segments[self.len - 1];
        last.eval(last.duration)
    }

    /// Joints every `dt` along the path, both ends included.
    pub fn samples(&self, dt: f64) -> impl Iterator<Item = JointVector> + '_ {
        let total = self.duration();
        let n = (total / dt).ceil() as usize;
        (0..=n).map(move |i| self.eval((i as f64 * dt).min(total)).q)
    }
}
