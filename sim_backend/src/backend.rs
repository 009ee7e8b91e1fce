//! The `Backend` trait: the one interface the daemon's peer (armsim) drives,
//! whatever sits behind it.
//!
//! The lifecycle follows ros2_control's hardware interfaces:
//! `configure` (arm model, world, initial state) → `activate` → any number of
//! `write` (one setpoint) / `read` (measured state) → `deactivate`; a
//! deactivated backend may be configured again.
//!
//! Time is always passed in, in nanoseconds on a clock of the caller's
//! choosing (armsim uses CLOCK_MONOTONIC; tests use a counter), so that every
//! model is deterministic. A backend never reads a clock itself.
//!
//! Implementations: [`crate::KinematicBackend`] today. A rigid-body physics
//! backend and a hardware-driver stub (drive state machines, bus cycle,
//! encoder feedback) are meant to implement this same trait and pass the same
//! [`crate::conformance`] suite; nothing here assumes kinematics-only motion.
use crate::error::BackendError;
use inchworm_kinematics::{ArmEnd, ArmModel, JointVector, Pose, World};
use inchworm_protocol::{Setpoint, SetpointVerdict};

/// Where the arm is when the backend is configured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialState {
    /// Joint positions, model numbering (radians).
    pub q: JointVector,
    /// The end that starts latched (its magnet starts energised).
    pub support: ArmEnd,
    /// Index into `World::bases` of the base the support end is latched to.
    pub support_base: usize,
    /// Roll of the support end about the base axis (radians).
    pub support_roll: f64,
}

impl InitialState {
    /// The world's start: end 0 latched on `bases[0]` with `start_roll`,
    /// joints at `home`, end 1 free.
    pub fn from_world(world: &World) -> InitialState {
        InitialState {
            q: JointVector::from(world.home),
            support: ArmEnd::End0,
            support_base: 0,
            support_roll: world.start_roll,
        }
    }
}

/// Everything `configure` needs.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendSetup {
    /// The arm (DH table and joint limits).
    pub arm: ArmModel,
    /// The bases and their capture envelope.
    pub world: World,
    /// Where the arm starts.
    pub initial: InitialState,
}

impl BackendSetup {
    /// A setup starting where the world says ([`InitialState::from_world`]).
    pub fn at_world_start(arm: ArmModel, world: World) -> BackendSetup {
        let initial = InitialState::from_world(&world);
        BackendSetup {
            arm,
            world,
            initial,
        }
    }
}

/// The measured state of one arm end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EndState {
    /// The electromagnet is energised.
    pub magnet_on: bool,
    /// The base this end is latched to (confirmed), if any.
    pub latched_base: Option<usize>,
    /// The last latch attempt of this end failed: the magnet was on for the
    /// settle time with the end outside every capture envelope. Cleared by a
    /// new attempt (magnet switched on again) or a confirmed latch.
    pub latch_failed: bool,
}

impl EndState {
    /// The end is latched to some base.
    pub fn is_latched(&self) -> bool {
        self.latched_base.is_some()
    }
}

/// What `read` reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredState {
    /// The time this state is valid at (ns, the caller's clock).
    pub time_ns: u64,
    /// Joint positions, model numbering (radians).
    pub q: JointVector,
    /// Joint velocities (rad/s).
    pub qd: JointVector,
    /// Per end, index 0 = end 0.
    pub ends: [EndState; 2],
    /// Neither end is latched: the arm floats. The daemon must never let
    /// this happen; a backend reports it rather than hiding it.
    pub free_floating: bool,
}

impl MeasuredState {
    /// The state of one end.
    pub fn end(&self, end: ArmEnd) -> &EndState {
        &self.ends[end.index()]
    }
}

/// A simulated or real arm behind the daemon's setpoints.
///
/// Contract (checked by [`crate::conformance`]):
/// - `write` applies a valid setpoint: joints move towards it, never faster
///   than their velocity limits; magnets follow the magnet commands.
/// - `write` refuses a setpoint with a wrong protocol version, a non-finite
///   value, or a position outside the joint limits, returns the reason, and
///   the arm holds where it is (magnet commands of a refused setpoint are
///   ignored too).
/// - Without setpoints for a while, the arm holds (a command watchdog).
/// - A latch is confirmed only with the magnet on and the end inside the
///   capture envelope of a base no other end is latched to; otherwise the
///   attempt is reported as failed.
/// - Time handed in never decreases.
pub trait Backend {
    /// A short name for messages (`kinematic`, ...).
    fn name(&self) -> &'static str;

    /// Take the arm model, world and initial state. Allowed when unconfigured
    /// or inactive; refused while active.
    fn configure(&mut self, setup: BackendSetup) -> Result<(), BackendError>;

    /// Start accepting setpoints; `now_ns` is the time origin of the model.
    fn activate(&mut self, now_ns: u64) -> Result<(), BackendError>;

    /// The measured state at `now_ns` (the model is advanced to it).
    /// Allowed once configured, active or not.
    fn read(&mut self, now_ns: u64) -> Result<MeasuredState, BackendError>;

    /// Apply one setpoint received at `now_ns`. A refused setpoint is
    /// `Ok(verdict)` with a `Rejected*` verdict; `Err` is lifecycle misuse.
    fn write(&mut self, setpoint: &Setpoint, now_ns: u64) -> Result<SetpointVerdict, BackendError>;

    /// Stop accepting setpoints; the arm holds.
    fn deactivate(&mut self) -> Result<(), BackendError>;

    /// World pose of an arm end's frame as the backend currently has it.
    fn end_pose_in_world(&self, end: ArmEnd) -> Result<Pose, BackendError>;
}
