//! The physics backend: a rigid-body arm (rapier3d-f64) with force-based
//! joint motors and electromagnets that hold by force.
//!
//! - [`options`]: motor gains, holding limits, gravity, the solver, the step.
//! - [`model`]: bodies and joints from the arm model (and why impulse joints).
//! - [`motors`]: motors re-framed at the reference; what the encoders read.
//! - [`latch`]: welds that hold up to a force and a torque.
//! - [`brakes`]: joint brakes that hold up to the arm file's brake torque, then slip.
//! - [`reference`]: what the motors pull to; a far setpoint approached within the limits.
//! - [`backend`]: the `Backend` itself.

pub mod backend;
pub mod brakes;
mod convert;
pub mod latch;
pub mod model;
pub mod motors;
pub mod options;
pub mod reference;

pub use backend::{PhysicsArm, PhysicsBackend};
pub use options::{body_masses, PhysicsOptions};
