//! Supervision of the backend, on the control loop: is it alive, did it restart, does it
//! report a fault, do the measured joints follow the commanded ones, do its latches match
//! what the daemon holds. It decides; the loop acts ([`Action`]). No allocation, no lock.
use inchworm_kinematics::{ArmModel, Chain, JointVector, World, JOINTS};
use inchworm_planner::stance::{latched_bases_of, Stance};
use inchworm_protocol::reason;
use inchworm_protocol::{DaemonFault, FaultCode, Feedback, Reason};

use super::abort::Abort;

/// How long the slowest joint may lag its setpoint at full speed before the gap is a
/// tracking error (s). The kinematic backend lags by one tick.
pub const TRACKING_WINDOW_S: f64 = 0.2;

/// The largest gap (rad) between a measured and a commanded joint, per joint: what the joint
/// covers at its velocity limit in [`TRACKING_WINDOW_S`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingBound {
    pub per_joint: [f64; JOINTS],
}

impl TrackingBound {
    pub fn from_model(model: &ArmModel) -> TrackingBound {
        TrackingBound {
            per_joint: model.limits.map(|l| l.max_velocity * TRACKING_WINDOW_S),
        }
    }

    /// The first joint whose gap exceeds its bound: (joint, gap).
    pub fn exceeded(
        &self,
        commanded: &JointVector,
        measured: &JointVector,
    ) -> Option<(usize, f64)> {
        (0..JOINTS)
            .map(|j| (j, (measured[j] - commanded[j]).abs()))
            .find(|&(j, gap)| gap.is_nan() || gap > self.per_joint[j])
    }
}

/// The arm's and world's fingerprints, apart and together, as they travel on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SetupFingerprints {
    pub setup: u64,
    pub arm: u64,
    pub world: u64,
}

/// Which part of the setup differs between daemon and backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetupMismatch {
    pub arm: bool,
    pub world: bool,
}

impl SetupMismatch {
    /// `arm`, `world`, `arm and world`, or `arm or world` when the backend does not say.
    pub fn parts(&self) -> &'static str {
        match (self.arm, self.world) {
            (true, false) => "arm",
            (false, true) => "world",
            (true, true) => "arm and world",
            (false, false) => "arm or world",
        }
    }
}

impl SetupFingerprints {
    pub fn of(model: &ArmModel, world: &World) -> SetupFingerprints {
        SetupFingerprints {
            setup: inchworm_kinematics::setup_fingerprint(model, world),
            arm: inchworm_kinematics::arm_fingerprint(model),
            world: inchworm_kinematics::world_fingerprint(world),
        }
    }

    pub fn of_feedback(fb: &Feedback) -> SetupFingerprints {
        SetupFingerprints {
            setup: fb.setup_fingerprint,
            arm: fb.arm_fingerprint,
            world: fb.world_fingerprint,
        }
    }

    /// What differs from `theirs`; `None` when they agree or either side does not say.
    pub fn mismatch(&self, theirs: &SetupFingerprints) -> Option<SetupMismatch> {
        if self.setup == 0 || theirs.setup == 0 || self.setup == theirs.setup {
            return None;
        }
        let differs = |ours: u64, other: u64| other != 0 && ours != other;
        Some(SetupMismatch {
            arm: differs(self.arm, theirs.arm),
            world: differs(self.world, theirs.world),
        })
    }
}

/// The fault the daemon holds for, with its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveFault {
    pub kind: DaemonFault,
    pub detail: Reason,
}

/// What the loop must do after supervision looked at a feedback or a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    Nothing,
    /// Stop the goal (if any) decelerating; it ends `aborted` with this cause.
    Abort(Abort),
    /// Hold from the measured joints `q` and their speeds `qd` in `stance`: decelerated
    /// to rest from where the arm is, within the latch-load rule's deceleration, never
    /// from the setpoint ahead of it; any goal ends `aborted` with `abort`.
    HoldAt {
        stance: Stance,
        q: JointVector,
        qd: JointVector,
        abort: Abort,
    },
}

/// Whether a goal runs when a feedback is judged: mid-goal a fault ends the goal, idle the
/// arm is only held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalActivity {
    /// A goal runs (or is ending).
    Running,
    /// No goal.
    Idle,
}

impl GoalActivity {
    /// `Running` when `busy`.
    pub fn of(busy: bool) -> GoalActivity {
        if busy {
            GoalActivity::Running
        } else {
            GoalActivity::Idle
        }
    }
}

/// What the daemon knows of its backend.
pub struct Supervisor {
    bound: TrackingBound,
    timeout_ns: u64,
    world: World,
    end0_chain: Chain,
    /// Chains rooted at end 0 and end 1, for the stance after a dropped latch.
    chains: [Chain; 2],
    fingerprints: SetupFingerprints,
    last_feedback_ns: u64,
    incarnation: u64,
    alive: bool,
    fault: Option<ActiveFault>,
}

impl Supervisor {
    /// Supervision of a backend whose first feedback arrived at `now_ns`.
    pub fn new(
        model: &ArmModel,
        world: &World,
        feedback_timeout_s: f64,
        fingerprints: SetupFingerprints,
        first: &Feedback,
        now_ns: u64,
    ) -> Supervisor {
        Supervisor {
            bound: TrackingBound::from_model(model),
            timeout_ns: (feedback_timeout_s * 1e9) as u64,
            world: world.clone(),
            end0_chain: Chain::new(model, inchworm_kinematics::ArmEnd::End0),
            chains: [
                Chain::new(model, inchworm_kinematics::ArmEnd::End0),
                Chain::new(model, inchworm_kinematics::ArmEnd::End1),
            ],
            fingerprints,
            last_feedback_ns: now_ns,
            incarnation: first.backend_incarnation,
            alive: true,
            fault: None,
        }
    }

    pub fn alive(&self) -> bool {
        self.alive
    }
    pub fn incarnation(&self) -> u64 {
        self.incarnation
    }
    pub fn fault(&self) -> Option<ActiveFault> {
        self.fault
    }
    /// Age of the newest feedback at `now_ns` (ns).
    pub fn feedback_age_ns(&self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(self.last_feedback_ns)
    }
    /// Goals start only with live feedback and no fault.
    pub fn accepts_goals(&self) -> bool {
        self.alive && self.fault.is_none()
    }

    /// Why a goal is refused now, if it is.
    pub fn refusal(&self) -> Option<Abort> {
        if let Some(f) = self.fault {
            return Some(Abort::fault_active(f.kind.name(), f.detail));
        }
        (!self.alive).then(Abort::backend_not_running)
    }

    fn raise(&mut self, kind: DaemonFault, detail: Reason) -> bool {
        let new = self.fault.map(|f| f.kind) != Some(kind);
        self.fault = Some(ActiveFault { kind, detail });
        new
    }

    fn clear(&mut self, kind: DaemonFault) {
        if self.fault.map(|f| f.kind) == Some(kind) {
            self.fault = None;
        }
    }

    /// Once per tick: a backend silent for longer than the timeout is lost.
    pub fn on_tick(&mut self, now_ns: u64) -> Action {
        let age_ms = self.feedback_age_ns(now_ns) / 1_000_000;
        if self.alive && self.feedback_age_ns(now_ns) > self.timeout_ns {
            self.alive = false;
            let detail = reason!("no feedback from the backend for {} ms", age_ms);
            self.raise(DaemonFault::BackendLost, detail);
            return Action::Abort(Abort::backend_lost(age_ms));
        }
        Action::Nothing
    }

    /// Whether the user's `reset` goes to the backend: it reports a fault of its own
    /// (a driver clears it with its fault-reset sequence) and answers.
    pub fn reset_goes_to_backend(&self) -> bool {
        self.alive && self.fault.map(|f| f.kind) == Some(DaemonFault::BackendFault)
    }

    /// `reset`: clears a latched fault whose cause is gone. `true` when one was cleared.
    pub fn reset(&mut self, commanded: &JointVector, measured: &JointVector) -> bool {
        let clearable = match self.fault.map(|f| f.kind) {
            Some(DaemonFault::LatchMismatch) => true,
            Some(DaemonFault::TrackingError) => self.bound.exceeded(commanded, measured).is_none(),
            _ => false,
        };
        if clearable && self.alive {
            self.fault = None;
        }
        clearable && self.alive
    }

    /// One feedback from the backend. `belief` and `commanded` are the daemon's stance and
    /// setpoint, `goal` whether a goal runs.
    pub fn on_feedback(
        &mut self,
        fb: &Feedback,
        now_ns: u64,
        belief: Stance,
        commanded: &JointVector,
        goal: GoalActivity,
    ) -> Action {
        let busy = goal == GoalActivity::Running;
        let was_lost = !self.alive;
        let restarted = fb.backend_incarnation != 0 && fb.backend_incarnation != self.incarnation;
        let silent_ms = self.feedback_age_ns(now_ns) / 1_000_000;
        self.last_feedback_ns = now_ns;
        self.alive = true;
        self.incarnation = fb.backend_incarnation;
        let measured = JointVector::from_column_slice(&fb.q);

        if was_lost || restarted {
            self.clear(DaemonFault::BackendLost);
            let why = if restarted {
                Abort::resync("backend restarted")
            } else {
                Abort::resync(format_args!("backend silent for {silent_ms} ms"))
            };
            return self.resync(fb, belief, measured, why);
        }
        if let Some(m) = self
            .fingerprints
            .mismatch(&SetupFingerprints::of_feedback(fb))
        {
            let detail = reason!("the backend runs another {} than the daemon", m.parts());
            if self.raise(DaemonFault::SetupMismatch, detail) {
                return Action::Abort(Abort::setup_mismatch(detail));
            }
            return Action::Nothing;
        }
        if let Some(action) = self.on_backend_fault(fb, belief, measured, busy) {
            return action;
        }
        self.on_tracking(fb, belief, commanded, measured, busy)
    }

    /// The backend's own fault in `fb`: raised, cleared, or none (`None`: supervision goes
    /// on to the tracking check).
    fn on_backend_fault(
        &mut self,
        fb: &Feedback,
        belief: Stance,
        measured: JointVector,
        busy: bool,
    ) -> Option<Action> {
        let backend_fault = match fb.fault() {
            Ok(FaultCode::None) => None,
            Ok(code) => Some(reason!("{}: {}", code.name(), fb.fault_detail)),
            Err(unknown) => Some(reason!("{}", unknown)),
        };
        // A torn-off latch: hold on the end still latched (once, when it is raised).
        if let (Ok(FaultCode::LatchDropped), Some(detail)) = (fb.fault(), backend_fault) {
            if self.raise(DaemonFault::BackendFault, detail) {
                return Some(self.latch_dropped(fb, belief, measured, detail));
            }
        }
        match backend_fault {
            None if self.fault.map(|f| f.kind) == Some(DaemonFault::BackendFault) => {
                // Cleared (a driver's fault reset): hold where the arm is, latches compared.
                self.fault = None;
                let stance = self.with_reported_swing(belief, fb);
                let why = Abort::resync("backend fault cleared");
                Some(self.resync(fb, stance, measured, why))
            }
            None => None,
            Some(detail) => {
                let new = self.raise(DaemonFault::BackendFault, detail);
                // Hold where the arm is, not along the path:
                // - mid-goal, when the arm cannot keep up (a tracking error): decelerating
                //   along the path would take the setpoint further ahead of it, and motors
                //   pulling towards it can load the support latch beyond its hold;
                // - once the goal is over, when a faulted drive or a lost bus does not
                //   follow (a driver quick-stops), so that a reset enables the drives
                //   without a jump or a chase.
                // No tracking check: the backend's fault is the one that counts. Any other
                // fault mid-goal decelerates, and a backend that still follows is brought
                // to rest by the setpoint, as after a stop.
                let hold_here = if busy {
                    new && lagging(fb)
                } else {
                    not_following(fb)
                };
                Some(if hold_here {
                    Action::HoldAt {
                        stance: self.with_reported_swing(belief, fb),
                        q: measured,
                        qd: JointVector::from_column_slice(&fb.qd),
                        abort: Abort::backend_fault(fb.fault(), detail),
                    }
                } else if new && busy {
                    Action::Abort(Abort::backend_fault(fb.fault(), detail))
                } else {
                    Action::Nothing
                })
            }
        }
    }

    /// The measured joints against the setpoint: a tracking error holds where the arm is.
    fn on_tracking(
        &mut self,
        fb: &Feedback,
        belief: Stance,
        commanded: &JointVector,
        measured: JointVector,
        busy: bool,
    ) -> Action {
        if let Some((joint, gap)) = self.bound.exceeded(commanded, &measured) {
            let detail = reason!(
                "joint {} is {:.3} rad from its setpoint (bound {:.3} rad)",
                joint + 1,
                gap,
                self.bound.per_joint[joint]
            );
            let new = self.raise(DaemonFault::TrackingError, detail);
            if busy && new {
                // As for a backend that reports its own tracking error: hold where the arm
                // is rather than decelerate along the path, ahead of the lagging arm.
                return Action::HoldAt {
                    stance: self.with_reported_swing(belief, fb),
                    q: measured,
                    qd: JointVector::from_column_slice(&fb.qd),
                    abort: Abort::tracking_error(detail),
                };
            }
            if !busy {
                // Holding where the arm is, not chasing the setpoint.
                return Action::HoldAt {
                    stance: belief,
                    q: measured,
                    qd: JointVector::from_column_slice(&fb.qd),
                    abort: Abort::tracking_error(detail),
                };
            }
        }
        Action::Nothing
    }

    /// After a restart or a silence: hold at the measured joints, and compare the backend's
    /// latches with the daemon's belief; on a mismatch adopt the backend's and raise a fault.
    fn resync(
        &mut self,
        fb: &Feedback,
        belief: Stance,
        measured: JointVector,
        why: Abort,
    ) -> Action {
        let believed = belief.latched_bases();
        let reported = latched_bases_of(&self.world, fb.latched_base);
        if reported == Ok(believed) {
            return Action::HoldAt {
                stance: belief,
                q: measured,
                qd: JointVector::from_column_slice(&fb.qd),
                abort: why,
            };
        }
        let adopted = reported.and_then(|latched| {
            Stance::from_backend(&self.world, &self.end0_chain, latched, &measured, None)
        });
        let detail = reason!(
            "{}: the daemon held end 0 {}, end 1 {}; the backend reports end 0 {}, end 1 {}{}",
            why.reason,
            self.base_text(believed[0]),
            self.base_text(believed[1]),
            self.base_text(reported.ok().and_then(|r| r[0])),
            self.base_text(reported.ok().and_then(|r| r[1])),
            if adopted.is_ok() {
                "; adopted the backend's"
            } else {
                ""
            }
        );
        self.raise(DaemonFault::LatchMismatch, detail);
        Action::HoldAt {
            stance: adopted.unwrap_or(belief),
            q: measured,
            qd: JointVector::from_column_slice(&fb.qd),
            abort: Abort::latch_mismatch(detail),
        }
    }

    /// A latch torn off: hold, in place, on the end still latched (its magnet stays on,
    /// the dropped end's goes off, which the backend takes as the acknowledgement); any
    /// goal ends with the backend's reason.
    fn latch_dropped(
        &mut self,
        fb: &Feedback,
        belief: Stance,
        measured: JointVector,
        detail: Reason,
    ) -> Action {
        let reported = latched_bases_of(&self.world, fb.latched_base).unwrap_or([None, None]);
        match inchworm_planner::latch_drop::stance_after_drop(
            &self.world,
            &self.chains,
            belief,
            reported,
            &measured,
        ) {
            Some(stance) => Action::HoldAt {
                stance,
                q: measured,
                qd: JointVector::from_column_slice(&fb.qd),
                abort: Abort::latch_dropped(stance.support.index(), detail),
            },
            None => Action::HoldAt {
                stance: belief,
                q: measured,
                qd: JointVector::from_column_slice(&fb.qd),
                abort: Abort::latch_dropped_no_end_holds(detail),
            },
        }
    }

    /// `belief` with the swing end as the backend reports it. A fault can stop a step
    /// between the swing end's release and its latch, where the step machine's stance
    /// still names the base the swing end left; the support end stays the daemon's (a
    /// difference there is a latch mismatch for `resync` to find).
    pub fn with_reported_swing(&self, belief: Stance, fb: &Feedback) -> Stance {
        match latched_bases_of(&self.world, fb.latched_base) {
            Ok(reported) => Stance {
                swing_base: reported[belief.swing().index()],
                ..belief
            },
            Err(_) => belief,
        }
    }

    fn base_text(&self, base: Option<usize>) -> &str {
        match base {
            Some(i) => self
                .world
                .bases
                .get(i)
                .map_or("on an unknown base", |b| b.name.as_str()),
            None => "free",
        }
    }
}

/// The backend reports that its joints lag their setpoints beyond its bound (the motors
/// cannot move the load).
fn lagging(fb: &Feedback) -> bool {
    matches!(fb.fault(), Ok(FaultCode::TrackingError))
}

/// The backend's fault means its joints do not follow setpoints (a faulted drive, a
/// lost fieldbus: the drives quick-stop).
fn not_following(fb: &Feedback) -> bool {
    matches!(
        fb.fault(),
        Ok(FaultCode::DriveFault) | Ok(FaultCode::BusLost)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_protocol::{AbortCause, FaultCode};

    fn setup() -> (ArmModel, World) {
        (
            ArmModel::preset("default").unwrap(),
            World::preset("default").unwrap(),
        )
    }

    fn start_feedback(world: &World, incarnation: u64) -> Feedback {
        let mut fb = Feedback::empty();
        fb.latched = [1, 0];
        fb.latched_base = [0, -1];
        fb.q = world.home;
        fb.backend_incarnation = incarnation;
        fb
    }

    /// The default world, the backend's first feedback there (incarnation 7), and a
    /// supervisor started on it with its stance and joints.
    fn started() -> (World, Feedback, Supervisor, Stance, JointVector) {
        let (_, world) = setup();
        let first = start_feedback(&world, 7);
        let (s, stance, q) = supervisor(&first);
        (world, first, s, stance, q)
    }

    /// `fb` reporting the backend fault `code`.
    fn faulted(fb: &Feedback, code: FaultCode) -> Feedback {
        let mut faulty = *fb;
        faulty.fault_code = code as u8;
        faulty
    }

    fn supervisor(first: &Feedback) -> (Supervisor, Stance, JointVector) {
        let (model, world) = setup();
        let s = Supervisor::new(&model, &world, 0.5, SetupFingerprints::default(), first, 0);
        (
            s,
            Stance::initial(&world),
            JointVector::from_column_slice(&world.home),
        )
    }

    #[test]
    fn silence_past_the_timeout_loses_the_backend_and_aborts() {
        let (_, world) = setup();
        let first = start_feedback(&world, 7);
        let (mut s, _, _) = supervisor(&first);
        assert_eq!(s.on_tick(400_000_000), Action::Nothing);
        assert!(s.accepts_goals());
        let Action::Abort(abort) = s.on_tick(600_000_000) else {
            panic!("no abort")
        };
        assert_eq!(abort.cause, AbortCause::BackendLost, "{abort:?}");
        assert!(
            abort.reason.as_str().starts_with("backend lost"),
            "{abort:?}"
        );
        assert!(!s.alive() && !s.accepts_goals());
        assert_eq!(s.fault().unwrap().kind, DaemonFault::BackendLost);
        // Said once, not every tick.
        assert_eq!(s.on_tick(700_000_000), Action::Nothing);
    }

    #[test]
    fn a_new_incarnation_holds_at_the_measured_joints() {
        let (world, _, mut s, stance, q) = started();
        let mut again = start_feedback(&world, 8);
        again.q[1] = 0.3;
        let action = s.on_feedback(&again, 1_000_000, stance, &q, GoalActivity::Idle);
        let Action::HoldAt { q: held, .. } = action else {
            panic!("{action:?}")
        };
        assert_eq!(held[1], 0.3);
        // Same latches: consistent, no fault.
        assert!(s.accepts_goals());
        assert_eq!(s.incarnation(), 8);
    }

    #[test]
    fn a_restart_with_other_latches_is_a_fault_until_reset() {
        let (world, _, mut s, _, q) = started();
        // The daemon believed end 1 on the wall as well.
        let belief = Stance {
            swing_base: Some(1),
            ..Stance::initial(&world)
        };
        let action = s.on_feedback(
            &start_feedback(&world, 9),
            1_000_000,
            belief,
            &q,
            GoalActivity::Idle,
        );
        let Action::HoldAt { stance, .. } = action else {
            panic!("{action:?}")
        };
        assert_eq!(
            stance,
            Stance::initial(&world),
            "the backend's latches are adopted"
        );
        assert_eq!(s.fault().unwrap().kind, DaemonFault::LatchMismatch);
        assert!(!s.accepts_goals());
        assert!(s.reset(&q, &q));
        assert!(s.accepts_goals());
    }

    #[test]
    fn a_backend_fault_aborts_once_and_clears_when_the_backend_does() {
        let (_, first, mut s, stance, q) = started();
        let mut faulty = faulted(&first, FaultCode::DriveFault);
        faulty.fault_detail = Reason::new("joint 3 drive");
        let Action::Abort(abort) = s.on_feedback(&faulty, 1, stance, &q, GoalActivity::Running)
        else {
            panic!("no abort")
        };
        assert_eq!(abort.cause, AbortCause::BackendFault, "{abort:?}");
        assert_eq!(
            abort.reason.as_str(),
            "backend fault: drive fault: joint 3 drive"
        );
        assert_eq!(
            s.on_feedback(&faulty, 2, stance, &q, GoalActivity::Running),
            Action::Nothing
        );
        assert!(!s.accepts_goals());
        assert!(s.reset_goes_to_backend());
        // Cleared: hold where the arm is (same latches, so no new fault).
        let action = s.on_feedback(&first, 3, stance, &q, GoalActivity::Idle);
        assert!(
            matches!(action, Action::HoldAt { abort, .. } if abort.cause == AbortCause::BackendResync && abort.reason.as_str() == "backend fault cleared"),
            "{action:?}"
        );
        assert!(s.accepts_goals());
        assert!(!s.reset_goes_to_backend());
        assert_eq!(
            s.on_feedback(&first, 4, stance, &q, GoalActivity::Idle),
            Action::Nothing
        );
    }

    #[test]
    fn idle_under_a_backend_fault_the_setpoint_is_where_the_arm_stopped() {
        let (model, _) = setup();
        let (_, first, mut s, stance, q) = started();
        let mut stopped = faulted(&first, FaultCode::DriveFault);
        // Quick-stopped far from the daemon's setpoint: no tracking error on top.
        stopped.q[2] += 3.0 * TrackingBound::from_model(&model).per_joint[2];
        assert!(matches!(
            s.on_feedback(&stopped, 1, stance, &q, GoalActivity::Running),
            Action::Abort(_)
        ));
        assert_eq!(
            s.on_feedback(&stopped, 2, stance, &q, GoalActivity::Running),
            Action::Nothing
        );
        let action = s.on_feedback(&stopped, 3, stance, &q, GoalActivity::Idle);
        let Action::HoldAt { q: held, .. } = action else {
            panic!("{action:?}")
        };
        assert_eq!(held[2], stopped.q[2]);
        assert_eq!(s.fault().unwrap().kind, DaemonFault::BackendFault);
    }

    #[test]
    fn a_fault_between_release_and_latch_takes_the_swing_end_as_the_backend_reports_it() {
        let (world, first, mut s, _, q) = started();
        // The machine's stance still names the wall the swing end left; it is free.
        let belief = Stance {
            swing_base: Some(1),
            ..Stance::initial(&world)
        };
        let faulty = faulted(&first, FaultCode::DriveFault);
        s.on_feedback(&faulty, 1, belief, &q, GoalActivity::Running);
        let Action::HoldAt { stance, .. } =
            s.on_feedback(&faulty, 2, belief, &q, GoalActivity::Idle)
        else {
            panic!("no hold")
        };
        assert_eq!(
            stance.swing_base, None,
            "no magnet on for an end in the air"
        );
        let Action::HoldAt { stance, .. } =
            s.on_feedback(&first, 3, belief, &q, GoalActivity::Idle)
        else {
            panic!("no hold")
        };
        assert_eq!(stance, Stance::initial(&world));
        assert!(s.accepts_goals(), "{:?}", s.fault());
    }

    #[test]
    fn a_backend_fault_cleared_with_other_latches_is_a_latch_mismatch() {
        let (_, first, mut s, stance, q) = started();
        let faulty = faulted(&first, FaultCode::LatchDropped);
        s.on_feedback(&faulty, 1, stance, &q, GoalActivity::Idle);
        // The support end's sensor no longer confirms the latch after the reset.
        let mut cleared = first;
        cleared.latched = [0, 0];
        cleared.latched_base = [-1, -1];
        assert!(matches!(
            s.on_feedback(&cleared, 2, stance, &q, GoalActivity::Idle),
            Action::HoldAt { .. }
        ));
        assert_eq!(s.fault().unwrap().kind, DaemonFault::LatchMismatch);
    }

    #[test]
    fn a_dropped_swing_latch_holds_on_the_support_and_says_why() {
        let (_, first, mut s, stance, q) = started();
        // Double support on the wall; the wall's latch tears off.
        let belief = Stance {
            swing_base: Some(1),
            ..stance
        };
        let mut torn = faulted(&first, FaultCode::LatchDropped);
        torn.fault_detail = Reason::new("end 1 tore off base 1");
        let action = s.on_feedback(&torn, 1, belief, &q, GoalActivity::Running);
        let Action::HoldAt {
            stance: held,
            abort,
            ..
        } = action
        else {
            panic!("{action:?}")
        };
        assert_eq!(held, stance, "held on end 0 alone");
        assert_eq!(abort.cause, AbortCause::LatchDropped, "{abort:?}");
        assert!(
            abort
                .reason
                .as_str()
                .starts_with("latch dropped, holding on end 0: latch dropped: end 1 tore off"),
            "{abort:?}"
        );
        assert!(!s.accepts_goals(), "the fault stands");
        // Said once; while it stands nothing more is done (the arm holds on end 0).
        assert_eq!(
            s.on_feedback(&torn, 2, held, &q, GoalActivity::Idle),
            Action::Nothing
        );
        assert!(!s.accepts_goals(), "the fault stands");
        // Acknowledged and cleared by the backend: held in place, latches agree, it goes.
        match s.on_feedback(&first, 3, held, &q, GoalActivity::Idle) {
            Action::HoldAt { stance, .. } => assert_eq!(stance, held),
            other => panic!("{other:?}"),
        }
        assert!(s.accepts_goals());
    }

    #[test]
    fn a_gap_beyond_the_bound_is_a_tracking_error() {
        let (model, _) = setup();
        let (_, first, mut s, stance, q) = started();
        let bound = TrackingBound::from_model(&model).per_joint[2];
        let mut near = first;
        near.q[2] += 0.5 * bound;
        assert_eq!(
            s.on_feedback(&near, 1, stance, &q, GoalActivity::Running),
            Action::Nothing
        );
        let mut far = first;
        far.q[2] += 2.0 * bound;
        // Mid-goal: the goal ends and the arm is held where it is at once, not decelerated
        // along the path ahead of it.
        let Action::HoldAt { q: held, abort, .. } =
            s.on_feedback(&far, 2, stance, &q, GoalActivity::Running)
        else {
            panic!("no hold")
        };
        assert_eq!(held[2], far.q[2]);
        assert_eq!(abort.cause, AbortCause::TrackingError, "{abort:?}");
        assert!(
            abort.reason.as_str().starts_with("tracking error: joint 3"),
            "{abort:?}"
        );
        // Idle: hold where the arm is instead of chasing the setpoint.
        let action = s.on_feedback(&far, 3, stance, &q, GoalActivity::Idle);
        assert!(matches!(action, Action::HoldAt { .. }), "{action:?}");
    }

    #[test]
    fn a_backend_tracking_error_mid_goal_holds_where_the_arm_is() {
        let (_, first, mut s, stance, q) = started();
        let mut lagging = faulted(&first, FaultCode::TrackingError);
        lagging.fault_detail = Reason::new("joint 3 is 0.210 rad from its reference");
        lagging.q[2] -= 0.1;
        let action = s.on_feedback(&lagging, 1, stance, &q, GoalActivity::Running);
        let Action::HoldAt { q: held, abort, .. } = action else {
            panic!("{action:?}")
        };
        assert_eq!(held[2], lagging.q[2]);
        assert_eq!(
            abort.cause,
            AbortCause::TrackingError,
            "the backend's own tracking error is a tracking error: {abort:?}"
        );
        assert!(
            abort.reason.as_str().contains("joint 3 is 0.210 rad"),
            "{abort:?}"
        );
        assert_eq!(s.fault().unwrap().kind, DaemonFault::BackendFault);
        // A drive fault mid-goal still decelerates first (the drive quick-stops anyway).
        let (mut s, stance, q) = supervisor(&first);
        let faulty = faulted(&first, FaultCode::DriveFault);
        assert!(matches!(
            s.on_feedback(&faulty, 1, stance, &q, GoalActivity::Running),
            Action::Abort(_)
        ));
    }

    #[test]
    fn a_different_setup_fingerprint_is_refused() {
        let (model, world) = setup();
        let first = start_feedback(&world, 7);
        let ours = SetupFingerprints::of(&model, &world);
        let mut s = Supervisor::new(&model, &world, 0.5, ours, &first, 0);
        let mut other = first;
        other.setup_fingerprint = ours.setup ^ 1;
        other.arm_fingerprint = ours.arm;
        other.world_fingerprint = ours.world ^ 1;
        let action = s.on_feedback(
            &other,
            1,
            Stance::initial(&world),
            &JointVector::from_column_slice(&world.home),
            GoalActivity::Running,
        );
        assert!(matches!(action, Action::Abort(_)), "{action:?}");
        let fault = s.fault().unwrap();
        assert_eq!(fault.kind, DaemonFault::SetupMismatch);
        assert!(
            fault.detail.as_str().contains("another world"),
            "{}",
            fault.detail
        );
    }
}
