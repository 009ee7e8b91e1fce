//! The backend lifecycle as types: a [`Backend`] is what can be configured
//! (its options, nothing of an arm yet), and configuring it returns its
//! [`ConfiguredBackend`], the model of one arm in one world, which is the
//! only thing that can be advanced, read, written or held. An unconfigured
//! backend has nothing to read, so no call on it can be made in the wrong
//! order: as with ethercrab's `SubDeviceGroup<PreOp>::into_op(self)`, the
//! transition consumes the earlier state and returns the next.
//!
//! The lifecycle follows ros2_control's hardware interfaces: `configure`
//! (arm model, world, initial state) → `activate` → any number of
//! `advance_to` / `write` / `read` → `deactivate` (→ `activate` again). To
//! configure anew, make a new backend: dropping the configured one releases
//! what it holds (a bus). Active and inactive are told apart by the
//! [`crate::Driver`]'s types ([`crate::ConfiguredDriver`],
//! [`crate::ActiveDriver`]), which also police time and the wire once for
//! every backend, so a backend only ever sees time that never decreases and
//! commands that passed the checks.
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

/// A simulated or real arm behind the daemon's setpoints, before it is
/// configured: its options. [`Backend::configure`] turns it into the model
/// that runs.
pub trait Backend: Send {
    /// The backend once configured.
    type Configured: ConfiguredBackend;

    /// A short name for messages (`kinematic`, `physics`, ...).
    fn name(&self) -> &'static str;

    /// Build the model from `setup`, which has passed [`BackendSetup::check`];
    /// the arm is then at the initial state. `Err` is a setup the backend
    /// cannot use (its own typed error says why).
    fn configure(self, setup: &BackendSetup) -> Result<Self::Configured, BackendError>;
}

/// A configured backend: one arm in one world.
///
/// Contract (checked by [`crate::conformance`]):
/// - just configured, the arm is where the setup says: the support end
///   latched on its base, magnet on; the other free, magnet off;
/// - `write` sets the reference: joints track it, never faster than their
///   velocity limits; magnets follow the magnet commands;
/// - `hold` makes the arm stand still where it is now (a refused setpoint,
///   the command watchdog, deactivation);
/// - a latch is confirmed only with the magnet on and the end inside the
///   capture envelope of a base no other end is latched to, for a settle
///   time; otherwise the attempt is reported as failed;
/// - a fault is reported in [`MeasuredState::fault`] and the backend keeps
///   running; `Err` is only for a start it cannot make.
///
/// On the runner's per-setpoint path (`advance_to`, `write`, `read`) it
/// should not allocate.
pub trait ConfiguredBackend: Send {
    /// A short name for messages (`kinematic`, `physics`, ...).
    fn name(&self) -> &'static str;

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

/// A backend chosen at run time (a [`crate::Registry`] row): any
/// [`Backend`], configured into a boxed [`ConfiguredBackend`]. It is itself a
/// [`Backend`], so the runner and the [`crate::Driver`] take it as they take
/// any other.
pub type AnyBackend = Box<dyn DynBackend>;

/// The object-safe face of [`Backend`], for [`AnyBackend`]; implemented for
/// every backend.
pub trait DynBackend: Send {
    /// [`Backend::name`].
    fn name(&self) -> &'static str;

    /// [`Backend::configure`], boxed.
    fn configure_boxed(
        self: Box<Self>,
        setup: &BackendSetup,
    ) -> Result<Box<dyn ConfiguredBackend>, BackendError>;
}

impl<B> DynBackend for B
where
    B: Backend + 'static,
    B::Configured: 'static,
{
    fn name(&self) -> &'static str {
        Backend::name(self)
    }

    fn configure_boxed(
        self: Box<Self>,
        setup: &BackendSetup,
    ) -> Result<Box<dyn ConfiguredBackend>, BackendError> {
        Ok(Box::new((*self).configure(setup)?))
    }
}

impl Backend for AnyBackend {
    type Configured = Box<dyn ConfiguredBackend>;

    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn configure(self, setup: &BackendSetup) -> Result<Self::Configured, BackendError> {
        <dyn DynBackend>::configure_boxed(self, setup)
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

impl<C: ConfiguredBackend + ?Sized> ConfiguredBackend for Box<C> {
    fn name(&self) -> &'static str {
        (**self).name()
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
