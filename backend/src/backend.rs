//! The `Backend` trait: the one interface behind the daemon's setpoints,
//! whatever sits there (a simulator, a hardware driver).
//!
//! The lifecycle follows ros2_control's hardware interfaces: `configure`
//! (arm model, world, initial state) → `activate` → any number of
//! `advance_to` / `write` / `read` → `deactivate`; a deactivated backend may
//! be configured again. A backend does not police this order, nor time, nor
//! the wire: the [`crate::Driver`] in front of it does, once for every
//! backend, and calls a backend's methods only in a valid order with time
//! that never decreases and commands that passed the checks.
//!
//! Time is always passed in, in nanoseconds on a clock of the caller's
//! choosing (the runner uses CLOCK_MONOTONIC; tests use a counter), so that
//! every model is deterministic. A backend never reads a clock itself. The
//! first time it is handed after `configure` is its time origin.
use crate::command::BackendCommand;
use crate::error::BackendError;
use crate::setup::BackendSetup;
use crate::state::{DriveReading, MeasuredState};
use inchworm_kinematics::{ArmEnd, Pose, JOINTS};

/// A simulated or real arm behind the daemon's setpoints.
///
/// Contract (checked by [`crate::conformance`]):
/// - after `configure`, the arm is where the setup says: the support end
///   latched on its base, magnet on; the other free, magnet off;
/// - `write` sets the reference: joints track it, never faster than their
///   velocity limits; magnets follow the magnet commands;
/// - `hold` makes the arm stand still where it is now (a refused setpoint,
///   the command watchdog, deactivation);
/// - a latch is confirmed only with the magnet on and the end inside the
///   capture envelope of a base no other end is latched to, for a settle
///   time; otherwise the attempt is reported as failed;
/// - a fault is reported in [`MeasuredState::fault`] and the backend keeps
///   running; `Err` is only for a setup it cannot use or a start it cannot
///   make.
///
/// `advance_to`, `read`, `write` and `hold` are called only once configured;
/// they may panic on an unconfigured backend. On the runner's per-setpoint
/// path they should not allocate.
pub trait Backend: Send {
    /// A short name for messages (`kinematic`, `physics`, ...).
    fn name(&self) -> &'static str;

    /// Build the model from `setup`, which has passed [`BackendSetup::check`].
    /// Replaces any earlier model; the arm is then at the initial state.
    fn configure(&mut self, setup: &BackendSetup) -> Result<(), BackendError>;

    /// Start following commands at `now_ns` (the backend has been advanced
    /// to it). Nothing to do for a simulator; a driver enables its drives.
    fn activate(&mut self, now_ns: u64) -> Result<(), BackendError> {
        let _ = now_ns;
        Ok(())
    }

    /// Advance the model to `now_ns` (never earlier than the last time) in
    /// the backend's fixed internal steps.
    fn advance_to(&mut self, now_ns: u64);

    /// The measured state at the time last advanced to.
    fn read(&self) -> MeasuredState;

    /// Take a new reference for the joints and the magnets, at the time last
    /// advanced to.
    fn write(&mut self, command: &BackendCommand);

    /// Stand still where the joints are now; magnet commands are kept as
    /// they were (a lost link never drops the arm).
    fn hold(&mut self);

    /// Stop following commands: by default, hold.
    fn deactivate(&mut self) {
        self.hold();
    }

    /// The user's `reset` (through the daemon) at the time last advanced to:
    /// clear a standing fault where the arm is (a driver runs its drives'
    /// fault-reset and enable sequence) and hold there. Called only on a
    /// request, never by itself. By default nothing: a simulator's faults
    /// clear by themselves or stand.
    fn reset_faults(&mut self) {}

    /// Each joint drive as last seen, for a backend that has drives; `None`
    /// (the default) for one that has none.
    fn drives(&self) -> Option<[DriveReading; JOINTS]> {
        None
    }
}

/// Queries only a simulator can answer: ground truth that a real arm does
/// not measure. The runner and the daemon never need them; tests and the
/// conformance suite do.
pub trait SimulatorQueries {
    /// World pose of an arm end's frame as the simulator has it.
    fn end_pose_in_world(&self, end: ArmEnd) -> Pose;

    /// Neither end is held by a base: the arm floats. The daemon must never
    /// let this happen.
    fn free_floating(&self) -> bool;
}

impl<B: Backend + ?Sized> Backend for Box<B> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn configure(&mut self, setup: &BackendSetup) -> Result<(), BackendError> {
        (**self).configure(setup)
    }
    fn activate(&mut self, now_ns: u64) -> Result<(), BackendError> {
        (**self).activate(now_ns)
    }
    fn advance_to(&mut self, now_ns: u64) {
        (**self).advance_to(now_ns)
    }
    fn read(&self) -> MeasuredState {
        (**self).read()
    }
    fn write(&mut self, command: &BackendCommand) {
        (**self).write(command)
    }
    fn hold(&mut self) {
        (**self).hold()
    }
    fn deactivate(&mut self) {
        (**self).deactivate()
    }
    fn reset_faults(&mut self) {
        (**self).reset_faults()
    }
    fn drives(&self) -> Option<[DriveReading; JOINTS]> {
        (**self).drives()
    }
}
