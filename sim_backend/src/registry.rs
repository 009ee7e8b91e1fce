//! The simulators armsim can run, by name: one row per backend. The first
//! is the default.
use crate::kinematic::KinematicBackend;
use inchworm_backend::{Backend, BackendEntry, Registry};

fn kinematic() -> Box<dyn Backend> {
    Box::new(KinematicBackend::new())
}

/// Every simulator, the default first.
pub const SIMULATORS: Registry = Registry::new(&[BackendEntry {
    name: "kinematic",
    summary:
        "ideal joints at their velocity limits, forward kinematics, magnets with a capture envelope",
    make: kinematic,
}]);
