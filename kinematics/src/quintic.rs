//! Quintic segments: position, velocity, acceleration fixed at both ends.
use crate::{model::JointLimits, JointVector, JOINTS};

/// Position, velocity, acceleration of all joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    pub q: JointVector,
    pub qd: JointVector,
    pub qdd: JointVector,
}

impl JointState {
    pub fn at_rest(q: JointVector) -> JointState {
        JointState { q, qd: JointVector::zeros(), qdd: JointVector::zeros() }
    }
}

/// A scalar quintic s(t) on [0, duration].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarQuintic {
    pub coefficients: [f64; 6],
    pub duration: f64,
}

impl ScalarQuintic {
    /// Boundary conditions (p, v, a) at t = 0 and t = duration.
    pub fn new(start: [f64; 3], end: [f64; 3], duration: f64) -> ScalarQuintic {
        let _ = (start, end, duration);
        todo!()
    }
    /// Rest-to-rest time scaling from 0 to 1.
    pub fn time_scaling(duration: f64) -> ScalarQuintic {
        ScalarQuintic::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], duration)
    }
    /// (position, velocity, acceleration) at t, clamped to [0, duration].
    pub fn eval(&self, t: f64) -> [f64; 3] {
        let _ = t;
        todo!()
    }
}

/// A joint-space quintic, one scalar quintic per joint, common duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointQuintic {
    pub joints: [ScalarQuintic; JOINTS],
    pub duration: f64,
}

impl JointQuintic {
    pub fn with_duration(start: &JointState, end: &JointState, duration: f64) -> JointQuintic {
        let _ = (start, end, duration);
        todo!()
    }
    /// The shortest duration that keeps every joint within its velocity and
    /// acceleration limits (scaled by `limit_fraction` in (0, 1]).
    pub fn shortest(start: &JointState, end: &JointState, limits: &[JointLimits; JOINTS], limit_fraction: f64) -> JointQuintic {
        let _ = (start, end, limits, limit_fraction);
        todo!()
    }
    /// State at t (clamped). No allocation.
    pub fn eval(&self, t: f64) -> JointState {
        let _ = t;
        todo!()
    }
}
