//! The phase changes of the step machine, as the model has them: one table
//! that the model (`step_model.rs`) draws its moves from and the soak
//! (`soak.rs`) holds the real machine to.
use inchworm_protocol::PhaseCode::{self, *};

/// Every allowed change of [`StepMachine::phase_code`](inchworm_daemon::r#loop::step_machine::StepMachine::phase_code)
/// from one tick to the next. `Stopping` is a stop under way (the trajectory
/// clock slowing, or a deceleration after an IK failure).
pub const TRANSITIONS: &[(PhaseCode, PhaseCode)] = &[
    // A goal starts with a release (swing end latched) or a transfer (swing end free).
    (Idle, Release),
    (Idle, Transfer),
    (Release, Retreat),
    (Release, Idle), // support not confirmed, unlatch timeout, or a stop: aborted at rest
    (Retreat, Transfer),
    (Transfer, Approach),
    (Approach, Latch),
    (Latch, DoubleSupport),
    (Latch, BackOff), // latch failed or timed out
    (Latch, Idle),    // ... while stopping: aborted at rest, no back-off
    (BackOff, Approach),
    (BackOff, Idle), // the last attempt failed: aborted at the pre-approach pose
    (DoubleSupport, SupportSwap),
    (SupportSwap, Idle), // the goal's last step: succeeded (or stopped after a step)
    (SupportSwap, Release), // the next step of a walk
    (SupportSwap, Transfer), // the next step, swing end free
    // A stop (or an IK failure) in motion slows to a hold.
    (Retreat, Stopping),
    (Transfer, Stopping),
    (Approach, Stopping),
    (BackOff, Stopping),
    (Retreat, Idle),
    (Transfer, Idle),
    (Approach, Idle),
    (Stopping, Idle),
];

/// Whether the machine may go from `from` to `to` in one tick.
pub fn transition_allowed(from: PhaseCode, to: PhaseCode) -> bool {
    from == to || TRANSITIONS.contains(&(from, to))
}

/// The phases the model may move to from `from`.
pub fn successors(from: PhaseCode) -> impl Iterator<Item = PhaseCode> {
    TRANSITIONS
        .iter()
        .filter(move |(f, _)| *f == from)
        .map(|(_, t)| *t)
}
