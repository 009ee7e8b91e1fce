//! armsim: the simulated arm behind the daemon's setpoints.
//!
//! - [`Backend`]: the lifecycle trait (configure, activate, read, write,
//!   deactivate) every backend implements; [`conformance`] is the suite each
//!   must pass.
//! - [`KinematicBackend`]: ideal joints, forward kinematics from the latched
//!   end, one [`Electromagnet`] per end with a capture envelope.
//! - [`run`]: the armsim process loop over iceoryx2 (setpoints in, feedback
//!   out), usable from the `armsim` binary or a thread of another process.

pub mod backend;
pub mod capture;
pub mod conformance;
pub mod electromagnet;
pub mod error;
pub mod kinematic;
pub mod runner;
pub mod setpoint_validation;

pub use backend::{Backend, BackendSetup, EndState, InitialState, MeasuredState};
pub use capture::{capture_offset, capturing_base, CaptureOffset};
pub use electromagnet::{Electromagnet, LatchChange, MagnetTiming};
pub use error::{BackendError, SimError};
pub use kinematic::{KinematicBackend, KinematicOptions};
pub use runner::{
    feedback_from, run, run_backend, BackendKind, SimConfig, SimReport, WaitMode, IDLE_FEEDBACK_PERIOD,
};
pub use setpoint_validation::validate_setpoint;
