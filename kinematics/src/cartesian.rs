//! Cartesian paths: a straight line for the position and a slerp for the
//! rotation, both driven by one path parameter s in [0, 1]. `CartesianLine`
//! is the geometry; `CartesianQuintic` times it with one quintic.
use crate::{
    quintic::{ScalarQuintic, ACCELERATION_PEAK, VELOCITY_PEAK},
    Pose,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Line + slerp from `start` to `end`, by path parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianLine {
    pub start: Pose,
    pub end: Pose,
    /// The rotation from start to end as a scaled axis (start frame).
    delta: Vector3<f64>,
}

impl CartesianLine {
    pub fn new(start: Pose, end: Pose) -> CartesianLine {
        let delta = (start.rotation.inverse() * end.rotation).scaled_axis();
        CartesianLine { start, end, delta }
    }
    /// The same path from `end` to `start`.
    pub fn reversed(&self) -> CartesianLine {
        CartesianLine::new(self.end, self.start)
    }
    /// Length of the line (m).
    pub fn length(&self) -> f64 {
        (self.end.translation.vector - self.start.translation.vector).norm()
    }
    /// Angle turned along the path (rad).
    pub fn angle(&self) -> f64 {
        self.delta.norm()
    }
    /// Pose at path parameter `s` (clamped to [0, 1]). No allocation.
    pub fn pose_at(&self, s: f64) -> Pose {
        let s = s.clamp(0.0, 1.0);
        let position = self
            .start
            .translation
            .vector
            .lerp(&self.end.translation.vector, s);
        let rotation = self.start.rotation * UnitQuaternion::from_scaled_axis(self.delta * s);
        Isometry3::from_parts(Translation3::from(position), rotation)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianQuintic {
    pub start: Pose,
    pub end: Pose,
    pub scaling: ScalarQuintic,
}

impl CartesianQuintic {
    pub fn new(start: Pose, end: Pose, duration: f64) -> CartesianQuintic {
        CartesianQuintic {
            start,
            end,
            scaling: ScalarQuintic::time_scaling(duration),
        }
    }
    /// Shortest duration that keeps linear speed/acceleration and angular
    /// speed/acceleration within the given bounds (rest-to-rest peaks in
    /// closed form: 1.875 D / T and 5.7735 D / T^2).
    pub fn shortest(
        start: Pose,
        end: Pose,
        max_speed: f64,
        max_acceleration: f64,
        max_angular_speed: f64,
        max_angular_acceleration: f64,
    ) -> CartesianQuintic {
        let distance = (end.translation.vector - start.translation.vector).norm();
        let angle = start.rotation.angle_to(&end.rotation);
        let mut duration = 0.0_f64;
        for (d, v, a) in [
            (distance, max_speed, max_acceleration),
            (angle, max_angular_speed, max_angular_acceleration),
        ] {
            if d > 0.0 {
                duration = duration
                    .max(VELOCITY_PEAK * d / v)
                    .max((ACCELERATION_PEAK * d / a).sqrt());
            }
        }
        CartesianQuintic::new(start, end, duration)
    }
    pub fn duration(&self) -> f64 {
        self.scaling.duration
    }
    /// Pose at t (clamped). No allocation.
    pub fn eval(&self, t: f64) -> Pose {
        let [s, _, _] = self.scaling.eval(t);
        CartesianLine::new(self.start, self.end).pose_at(s)
    }
    /// Linear and angular speed at t (m/s, rad/s).
    pub fn speeds(&self, t: f64) -> (f64, f64) {
        let [_, ds, _] = self.scaling.eval(t);
        let distance = (self.end.translation.vector - self.start.translation.vector).norm();
        let angle = self.start.rotation.angle_to(&self.end.rotation);
        (distance * ds.abs(), angle * ds.abs())
    }
}
