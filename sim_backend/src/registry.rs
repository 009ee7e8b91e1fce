//! The simulators armsim can run, by name: one row per backend. The first
//! is the default.
use crate::kinematic::KinematicBackend;
use crate::physics::PhysicsBackend;
use inchworm_backend::{AnyBackend, BackendEntry, Registry};

fn kinematic() -> AnyBackend {
    Box::new(KinematicBackend::new())
}

fn physics() -> AnyBackend {
    Box::new(PhysicsBackend::new())
}

/// Every simulator, the default first.
pub const SIMULATORS: Registry = Registry::new(&[
    BackendEntry {
        name: "kinematic",
        summary: "ideal joints at their velocity limits, forward kinematics, magnets with a capture envelope",
        make: kinematic,
    },
    BackendEntry {
        name: "physics",
        summary: "rigid-body links (rapier3d), force-based joint motors, magnets that hold up to a force",
        make: physics,
    },
]);

/// `--backend NAME`: a simulator from [`SIMULATORS`], by name. The one definition of the
/// flag that armsim, `armctl demo` and `armctl bench` flatten in.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct SimulatorArg {
    /// The simulator (`armsim --list-backends` says what each models).
    #[arg(long = "backend", value_name = "NAME", default_value = SIMULATORS.default_name(),
          value_parser = clap::builder::PossibleValuesParser::new(SIMULATORS.names()))]
    pub name: String,
}
