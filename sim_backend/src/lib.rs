//! armsim: the simulators behind the daemon's setpoints. The boundary they
//! plug into (the `Backend` trait, the runner, the conformance suite) is the
//! `inchworm-backend` crate; this crate holds only simulators.
//!
//! - [`KinematicBackend`]: ideal joints, forward kinematics from the latched
//!   end, one [`Electromagnet`](inchworm_kinematics::Electromagnet) per end with a capture envelope.
//! - [`PhysicsBackend`]: a rigid-body arm (rapier3d-f64) with force-based
//!   joint motors and magnets that hold up to a force and a torque.
//! - [`SIMULATORS`]: the simulators by name (`armsim --backend NAME`).

pub mod inject;
pub mod kinematic;
mod magnet_ends;
pub mod physics;
pub mod registry;

/// How the runner waits for setpoints (the boundary's; re-exported for the
/// callers that pick it beside a simulator).
pub use inchworm_backend::WaitMode;
pub use inject::{SimInjection, SimInjectionError};
pub use kinematic::{KinematicArm, KinematicBackend, KinematicOptions};
pub use physics::{PhysicsArm, PhysicsBackend, PhysicsOptions};
pub use registry::{SimulatorArg, SIMULATORS};
