//! Why a goal ends without succeeding: an [`Abort`] is the cause on the wire
//! ([`AbortCause`], which clients and tests compare) and its text for people (which
//! carries the values). Every one the daemon produces is made here, by one constructor
//! per way a goal can end so, and nowhere else: the words of a cause are written once
//! (the README's promise that no other case says "the daemon is shutting down" is this
//! file). Nothing here allocates: the loop thread builds them.
use core::fmt::Display;
use inchworm_protocol::{
    reason, AbortCause, CommandResponse, FaultCode, HoldTestResult, Reason, UnknownCode,
    PROTOCOL_VERSION,
};

/// The words of a shutdown, the only place they are written.
const SHUTTING_DOWN: &str = "the daemon is shutting down";
/// The words of `armctl stop`.
const STOPPED_BY_REQUEST: &str = "stopped by request";

/// A cause and its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Abort {
    /// What clients tell apart.
    pub cause: AbortCause,
    /// What people read (the cause's words and its values).
    pub reason: Reason,
}

impl Abort {
    const fn new(cause: AbortCause, reason: Reason) -> Abort {
        Abort { cause, reason }
    }

    /// No cause: the goal succeeded.
    pub fn none() -> Abort {
        Abort::new(AbortCause::None, Reason::empty())
    }

    /// armd was told to exit with the goal running or waiting.
    pub fn shutdown() -> Abort {
        Abort::new(AbortCause::Shutdown, Reason::new(SHUTTING_DOWN))
    }

    /// `armctl stop`, the goal ended at rest (or its plan was given up).
    pub fn stopped() -> Abort {
        Abort::new(
            AbortCause::StoppedByRequest,
            Reason::new(STOPPED_BY_REQUEST),
        )
    }

    /// `armctl stop`, the goal ended in double support after step `done` of `total`.
    pub fn stopped_after(done: usize, total: usize) -> Abort {
        Abort::new(
            AbortCause::StoppedByRequest,
            reason!("{STOPPED_BY_REQUEST} after step {done} of {total}"),
        )
    }

    /// No feedback for `age_ms`.
    pub fn backend_lost(age_ms: u64) -> Abort {
        Abort::new(
            AbortCause::BackendLost,
            reason!("backend lost: no feedback for {age_ms} ms"),
        )
    }

    /// A resynchronisation with the backend (`why`: restarted, silent, fault cleared).
    pub fn resync(why: impl Display) -> Abort {
        Abort::new(AbortCause::BackendResync, reason!("{why}"))
    }

    /// The backend runs another setup (`detail` says which part).
    pub fn setup_mismatch(detail: impl Display) -> Abort {
        Abort::new(
            AbortCause::SetupMismatch,
            reason!("setup mismatch: {detail}"),
        )
    }

    /// The backend reports a fault (`code`, as decoded from its feedback): its own
    /// tracking error is a [`AbortCause::TrackingError`], any other a
    /// [`AbortCause::BackendFault`].
    pub fn backend_fault(code: Result<FaultCode, UnknownCode>, detail: impl Display) -> Abort {
        let cause = match code {
            Ok(FaultCode::TrackingError) => AbortCause::TrackingError,
            _ => AbortCause::BackendFault,
        };
        Abort::new(cause, reason!("backend fault: {detail}"))
    }

    /// A joint off its setpoint beyond the bound, or the backend's tracking error.
    pub fn tracking_error(detail: impl Display) -> Abort {
        Abort::new(
            AbortCause::TrackingError,
            reason!("tracking error: {detail}"),
        )
    }

    /// The backend's latches differ from the daemon's stance.
    pub fn latch_mismatch(detail: impl Display) -> Abort {
        Abort::new(
            AbortCause::LatchMismatch,
            reason!("latch mismatch: {detail}"),
        )
    }

    /// A latch let go; the arm holds on end `holding_end`.
    pub fn latch_dropped(holding_end: usize, detail: impl Display) -> Abort {
        Abort::new(
            AbortCause::LatchDropped,
            reason!("latch dropped, holding on end {holding_end}: {detail}"),
        )
    }

    /// A latch let go and neither end holds.
    pub fn latch_dropped_no_end_holds(detail: impl Display) -> Abort {
        Abort::new(
            AbortCause::LatchDropped,
            reason!("latch dropped and no end holds: {detail}"),
        )
    }

    /// The latch on `base` was not confirmed after `attempts`.
    pub fn latch_not_confirmed(base: impl Display, attempts: u32) -> Abort {
        Abort::new(
            AbortCause::LatchNotConfirmed,
            reason!("latch not confirmed on base {base} after {attempts} attempts"),
        )
    }

    /// The support end `end` is not confirmed latched: no release.
    pub fn support_not_latched(end: usize) -> Abort {
        Abort::new(
            AbortCause::SupportNotLatched,
            reason!("support end {end} is not confirmed latched; release refused"),
        )
    }

    /// The unlatch of end `end` was not confirmed within `timeout_s`.
    pub fn unlatch_not_confirmed(end: usize, timeout_s: f64) -> Abort {
        Abort::new(
            AbortCause::UnlatchNotConfirmed,
            reason!("unlatch of end {end} not confirmed within {timeout_s:.2} s"),
        )
    }

    /// Inverse kinematics failed at `t_s` into a Cartesian move.
    pub fn ik_failed(t_s: f64, error: impl Display) -> Abort {
        Abort::new(
            AbortCause::IkFailed,
            reason!("inverse kinematics failed at t = {t_s:.3} s: {error}"),
        )
    }

    /// Step `step` of `total` has no plan.
    pub fn no_plan(step: usize, total: usize) -> Abort {
        Abort::new(
            AbortCause::NoPlan,
            reason!("step {step} of {total} has no plan"),
        )
    }

    /// The goal left the machine without an outcome (a defect).
    pub fn no_outcome() -> Abort {
        Abort::new(
            AbortCause::NoOutcome,
            Reason::new("goal left idle without an outcome"),
        )
    }

    /// The loop already runs a goal.
    pub fn busy() -> Abort {
        Abort::new(AbortCause::Busy, Reason::new("busy"))
    }

    /// A goal is running or being planned (the command thread's refusal).
    pub fn busy_with_goal() -> Abort {
        Abort::new(
            AbortCause::Busy,
            Reason::new("busy: a goal is running; wait for it or send stop"),
        )
    }

    /// The loop has not taken the previous goal yet.
    pub fn busy_handing_over() -> Abort {
        Abort::new(
            AbortCause::Busy,
            Reason::new("busy: the loop has not taken the previous goal yet"),
        )
    }

    /// The arm moved between the plan and its start.
    pub fn stance_changed() -> Abort {
        Abort::new(
            AbortCause::StanceChanged,
            Reason::new("the arm moved after the goal was planned; send it again"),
        )
    }

    /// A fault stands that `armctl reset` must acknowledge (`kind`, `detail`).
    pub fn fault_active(kind: impl Display, detail: impl Display) -> Abort {
        Abort::new(AbortCause::FaultActive, reason!("fault: {kind}: {detail}"))
    }

    /// The backend has not answered yet.
    pub fn backend_not_running() -> Abort {
        Abort::new(
            AbortCause::BackendNotRunning,
            Reason::new("no live feedback from the backend"),
        )
    }

    /// The planner refused the goal (`why`, the planner's own words).
    pub fn plan_refused(why: impl Display) -> Abort {
        Abort::new(AbortCause::PlanRefused, reason!("{why}"))
    }

    /// The request could not be read (`why`).
    pub fn bad_request(why: impl Display) -> Abort {
        Abort::new(AbortCause::BadRequest, reason!("{why}"))
    }

    /// A command of protocol version `found`.
    pub fn version_unsupported(found: u32) -> Abort {
        Abort::new(
            AbortCause::BadRequest,
            reason!("protocol version {found} not supported (daemon speaks {PROTOCOL_VERSION})"),
        )
    }

    /// A command that cannot be read (`detail` says how).
    pub fn malformed(detail: impl Display) -> Abort {
        Abort::new(
            AbortCause::BadRequest,
            reason!("malformed command: {detail}"),
        )
    }

    /// The daemon waits for its backend's first answer.
    pub fn waiting_for_backend() -> Abort {
        Abort::new(
            AbortCause::BackendNotRunning,
            Reason::new(
                "the daemon is waiting for its backend (armsim or armhw) to answer; try again when `armctl status` shows idle",
            ),
        )
    }

    /// The backend has been silent for `age_ms`.
    pub fn no_live_feedback(age_ms: u64) -> Abort {
        Abort::new(
            AbortCause::BackendNotRunning,
            reason!(
                "no live feedback from the backend ({age_ms} ms since the last); the arm holds"
            ),
        )
    }

    /// A fault stands (`kind`, `detail`); `remedy` says what clears it.
    pub fn fault_holds(kind: impl Display, detail: impl Display, remedy: impl Display) -> Abort {
        Abort::new(
            AbortCause::FaultActive,
            reason!("fault: {kind}: {detail}; the arm holds ({remedy})"),
        )
    }

    /// `armctl reset` refused: the fault (`kind`, `detail`) is not one a reset clears.
    pub fn reset_cannot_clear(
        kind: impl Display,
        detail: impl Display,
        remedy: impl Display,
    ) -> Abort {
        Abort::new(
            AbortCause::FaultActive,
            reason!("fault: {kind}: {detail}; reset cannot clear it ({remedy})"),
        )
    }

    /// The arm's stance changed while the goal was planned.
    pub fn moved_while_planned() -> Abort {
        Abort::new(
            AbortCause::StanceChanged,
            Reason::new("the arm moved while the goal was planned; send it again"),
        )
    }

    /// An emergency stop from `source` ended the goal.
    pub fn emergency_stop(source: impl Display) -> Abort {
        Abort::new(
            AbortCause::EmergencyStop,
            reason!("emergency stop ({source})"),
        )
    }

    /// An emergency stop from `source` stands (in `state`): the goal is refused.
    pub fn emergency_stop_engaged(source: impl Display, state: impl Display) -> Abort {
        Abort::new(
            AbortCause::EmergencyStop,
            reason!(
                "emergency stop ({source}, {state}): `armctl estop --release`, then `armctl reset`"
            ),
        )
    }

    /// A jog runs: the goal is refused until it comes to a hold.
    pub fn busy_jogging() -> Abort {
        Abort::new(
            AbortCause::Busy,
            Reason::new("busy: a jog runs; wait for it to come to a hold"),
        )
    }

    /// `armctl reset` after an emergency stop: the arm holds from the measured joints.
    pub fn emergency_stop_reset() -> Abort {
        Abort::new(
            AbortCause::EmergencyStop,
            Reason::new("emergency stop reset"),
        )
    }

    /// An emergency stop from `source` stands (in `state`) with the arm braked: the
    /// goal is refused before it is planned.
    pub fn emergency_stop_braked(source: impl Display, state: impl Display) -> Abort {
        Abort::new(
            AbortCause::EmergencyStop,
            reason!(
                "emergency stop ({source}, {state}): the arm is braked; `armctl estop --release`, then `armctl reset`"
            ),
        )
    }

    /// `estop --release` or `reset` refused by the emergency stop (`why`, its error).
    pub fn emergency_stop_refused(why: impl Display) -> Abort {
        Abort::new(AbortCause::EmergencyStop, reason!("{why}"))
    }

    /// The loop has published no snapshot yet.
    pub fn loop_not_started() -> Abort {
        Abort::new(
            AbortCause::BackendNotRunning,
            Reason::new("the daemon's loop has not started"),
        )
    }

    /// A jog command that cannot be read (`detail` says how).
    pub fn malformed_jog(detail: impl Display) -> Abort {
        Abort::new(AbortCause::BadRequest, reason!("malformed jog: {detail}"))
    }

    /// The new latch on `base` failed its hold test `test` as `result` says (it let
    /// go under the pull, or its coil current fell below holding): the old support is
    /// kept.
    pub fn hold_test_failed(
        base: impl Display,
        test: &crate::r#loop::step_machine::HoldTest,
        result: HoldTestResult,
    ) -> Abort {
        let pulled_mm = test.pulled_m() * 1e3;
        let (force_n, torque_nm) = test.peak_load;
        let reason = match result {
            HoldTestResult::CoilLow => reason!(
                "hold test failed on base {base}: the coil current was {:.0} mA, below holding, at a pull of {pulled_mm:.1} mm; the old support still holds",
                test.coil_min_ma
            ),
            _ => reason!(
                "hold test failed on base {base}: the latch let go under a pull of {pulled_mm:.1} mm ({force_n:.0} N, {torque_nm:.1} N m); the old support still holds"
            ),
        };
        Abort::new(AbortCause::HoldTestFailed, reason)
    }

    /// A jog refused (`detail` says why).
    pub fn jog_refused(detail: impl Display) -> Abort {
        Abort::new(AbortCause::JogRefused, reason!("jog refused: {detail}"))
    }

    /// The loop has not taken the previous jog commands yet.
    pub fn busy_jog_queue() -> Abort {
        Abort::new(
            AbortCause::Busy,
            Reason::new("busy: the loop has not taken the last jog commands yet"),
        )
    }

    /// The answer refusing a command for this cause.
    pub fn response(self) -> CommandResponse {
        CommandResponse::rejected(self.cause, self.reason.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_constructor_carries_its_cause_and_its_words() {
        let shutdown = Abort::shutdown();
        assert_eq!(shutdown.cause, AbortCause::Shutdown);
        assert_eq!(shutdown.reason.as_str(), "the daemon is shutting down");
        let stopped = Abort::stopped_after(1, 2);
        assert_eq!(stopped.cause, AbortCause::StoppedByRequest);
        assert_eq!(
            stopped.reason.as_str(),
            "stopped by request after step 1 of 2"
        );
        let lost = Abort::backend_lost(512);
        assert_eq!(lost.cause, AbortCause::BackendLost);
        assert_eq!(lost.reason.as_str(), "backend lost: no feedback for 512 ms");
        assert_eq!(Abort::none().cause, AbortCause::None);
        assert!(Abort::none().reason.is_empty());
    }
}
