//! Cartesian quintic: straight-line position, slerped rotation, one quintic
//! time scaling for both.
use crate::{quintic::ScalarQuintic, Pose};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianQuintic {
    pub start: Pose,
    pub end: Pose,
    pub scaling: ScalarQuintic,
}

impl CartesianQuintic {
    pub fn new(start: Pose, end: Pose, duration: f64) -> CartesianQuintic {
        CartesianQuintic { start, end, scaling: ScalarQuintic::time_scaling(duration) }
    }
    /// Shortest duration that keeps linear speed/acceleration and angular
    /// speed/acceleration within the given bounds.
    pub fn shortest(start: Pose, end: Pose, max_speed: f64, max_acceleration: f64, max_angular_speed: f64, max_angular_acceleration: f64) -> CartesianQuintic {
        let _ = (start, end, max_speed, max_acceleration, max_angular_speed, max_angular_acceleration);
        todo!()
    }
    pub fn duration(&self) -> f64 {
        self.scaling.duration
    }
    /// Pose at t (clamped). No allocation.
    pub fn eval(&self, t: f64) -> Pose {
        let _ = t;
        todo!()
    }
}
