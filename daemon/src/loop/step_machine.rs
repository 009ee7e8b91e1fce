//! The step state machine: release, retreat, transfer, approach, latch (with
//! bounded retries), double support, support swap. It advances once per tick,
//! driven by the backend's latch and unlatch confirmations. No allocation.
use super::abort::Abort;
use inchworm_kinematics::quintic::{ACCELERATION_PEAK, VELOCITY_PEAK};
use inchworm_kinematics::{
    jacobian, ArmEnd, ArmModel, Chain, JointLimits, JointQuintic, JointState, JointVector, World,
    JOINTS,
};
use inchworm_planner::cartesian_track::CartesianTrack;
use inchworm_planner::latch_load::{LATCH_RATING, SLOWEST_TIMING_FRACTION};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{StepPlan, WalkPlan};
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::{AbortCause, HoldTestResult, LatchHealth, Name, OutcomeCode, PhaseCode};

/// The backend's latest word, as the machine reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackView {
    pub latched: [bool; 2],
    pub latch_failed: [bool; 2],
    /// Each magnet is on: on a backend with a current sense, its coil current is up
    /// to holding (the backend's own threshold).
    pub magnet_on: [bool; 2],
    /// Each end's coil current (mA); 0 from a backend that senses none.
    pub coil_current_ma: [f64; 2],
    pub q: JointVector,
    /// Measured joint efforts (N m); zero from a backend that models none.
    pub effort: JointVector,
}

impl FeedbackView {
    /// The machine's view of a feedback.
    pub fn of(fb: &inchworm_protocol::Feedback) -> FeedbackView {
        FeedbackView {
            latched: [fb.is_latched(0), fb.is_latched(1)],
            latch_failed: [fb.latch_failed[0] != 0, fb.latch_failed[1] != 0],
            magnet_on: [fb.magnet_on[0] != 0, fb.magnet_on[1] != 0],
            coil_current_ma: fb.coil_current_ma,
            q: JointVector::from_column_slice(&fb.q),
            effort: JointVector::from_column_slice(&fb.effort),
        }
    }

    /// An arm at `q` with the `latched` ends latched and their magnets on, no
    /// efforts or currents sensed.
    pub fn at_rest(latched: [bool; 2], q: JointVector) -> FeedbackView {
        FeedbackView {
            latched,
            latch_failed: [false; 2],
            magnet_on: latched,
            coil_current_ma: [0.0; 2],
            q,
            effort: JointVector::zeros(),
        }
    }
}

// Each phase of a step carries the step it belongs to (a copy of its plan, a
// few KiB) and its own progress, so nothing on the loop looks a step up and
// `expect`s it; phases live inline in the machine (no heap on the loop), so
// the size difference between variants is the price of no boxing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Release {
        step: StepPlan,
        waited: f64,
    },
    Retreat {
        step: StepPlan,
        track: CartesianTrack,
    },
    Transfer {
        step: StepPlan,
        t: f64,
    },
    /// `attempts`: latch attempts of this step that failed so far.
    Approach {
        step: StepPlan,
        track: CartesianTrack,
        attempts: u32,
    },
    /// `energised`: the magnet is on (first the swing end settles, magnet off).
    Latch {
        step: StepPlan,
        waited: f64,
        attempts: u32,
        energised: bool,
    },
    BackOff {
        step: StepPlan,
        track: CartesianTrack,
        attempts: u32,
    },
    /// The new latch's hold test ([`HoldTest`]), both ends latched.
    HoldTest {
        step: StepPlan,
        test: HoldTest,
    },
    DoubleSupport {
        step: StepPlan,
        waited: f64,
    },
    SupportSwap {
        step: StepPlan,
    },
    Decelerate {
        segment: JointQuintic,
        t: f64,
    },
}

impl Phase {
    /// The step this phase belongs to (none when idle or decelerating).
    fn step(&self) -> Option<&StepPlan> {
        match self {
            Phase::Release { step, .. }
            | Phase::Retreat { step, .. }
            | Phase::Transfer { step, .. }
            | Phase::Approach { step, .. }
            | Phase::Latch { step, .. }
            | Phase::BackOff { step, .. }
            | Phase::HoldTest { step, .. }
            | Phase::DoubleSupport { step, .. }
            | Phase::SupportSwap { step } => Some(step),
            Phase::Idle | Phase::Decelerate { .. } => None,
        }
    }
}

/// A backend's `latch failed` ends an attempt only once the energised latch phase has
/// waited this long (s): until the backend has seen the magnet on again, the flag may
/// still stand from the attempt before.
pub const LATCH_FAILED_GRACE_S: f64 = 0.05;

/// The hold test of a new latch, run when its sensor confirms and before the old
/// support may let go: the setpoint pulls the new end back along its base axis by up to
/// `hold_test_pull_m` (the joints move by the chain's least-norm solution, a fixed
/// direction taken at the latch), ramps in, holds, ramps out, while the latch sensor
/// must confirm throughout. The pull stops growing once the load on the new latch, as
/// the measured joint efforts tell it (`tau = J^T w`), reaches the share of the latch's
/// rating the tuning allows. The magnet must stay on throughout: on a backend with a
/// current sense its coil current must stay up to holding, the backend's word for it
/// (a coil that grips with too little current fails the test before the pull tears
/// it). No allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldTest {
    /// The joints at the latch (the setpoint the test starts and ends at).
    pub q0: JointVector,
    /// The joint motion of the full pull.
    pull: JointVector,
    /// Time into the test (s).
    t: f64,
    /// The share of the full pull the setpoint has (0 to 1), and the largest it had.
    applied: f64,
    peak_applied: f64,
    /// Once the load reached its bound: the share the pull stays at.
    capped: Option<f64>,
    /// Length of the full pull (m).
    full_m: f64,
    /// The ramp in and out (s): the tuning's, longer where a joint's pull would
    /// accelerate beyond the hold's acceleration.
    ramp_s: f64,
    /// The largest load on the new latch seen (N, N m).
    pub peak_load: (f64, f64),
    /// The lowest coil current of the new latch seen (mA).
    pub coil_min_ma: f64,
}

impl HoldTest {
    /// The test of the latch `step` made, the arm at `q0` on `chain` (the support's),
    /// no joint accelerating beyond `acceleration` (the hold's, per joint).
    pub fn new(
        chain: &Chain,
        step: &StepPlan,
        q0: JointVector,
        coil_ma: f64,
        tuning: &StepTuning,
        acceleration: &[f64; JOINTS],
    ) -> HoldTest {
        let pull_m = tuning.hold_test_pull_m;
        let line = step.approach.line;
        let away = line.start.translation.vector - line.end.translation.vector;
        let direction = away
            .try_normalize(1e-9)
            .unwrap_or_else(nalgebra::Vector3::zeros);
        let j = jacobian(chain, &q0);
        let twist = nalgebra::Vector6::new(
            direction.x * pull_m,
            direction.y * pull_m,
            direction.z * pull_m,
            0.0,
            0.0,
            0.0,
        );
        // Least-norm joint motion, damped a little against a near-singular pose.
        let jjt = j * j.transpose() + nalgebra::Matrix6::identity() * 1e-6;
        let pull = jjt
            .try_inverse()
            .map_or_else(JointVector::zeros, |inverse| {
                j.transpose() * (inverse * twist)
            });
        // The smooth ramp's peak acceleration is 6 d / T^2 for a joint moving d.
        let ramp_s = (0..JOINTS)
            .filter(|&j| acceleration[j] > 0.0)
            .map(|j| (6.0 * pull[j].abs() / acceleration[j]).sqrt())
            .fold(tuning.hold_test_ramp_s.max(0.0), f64::max);
        HoldTest {
            q0,
            pull,
            t: 0.0,
            applied: 0.0,
            peak_applied: 0.0,
            capped: None,
            full_m: pull_m,
            ramp_s,
            peak_load: (0.0, 0.0),
            coil_min_ma: coil_ma,
        }
    }

    fn duration(&self, tuning: &StepTuning) -> f64 {
        2.0 * self.ramp_s + tuning.hold_test_hold_s.max(0.0)
    }

    /// The share of the full pull at time `t`: a smooth ramp in, the hold, a ramp out.
    fn profile(&self, t: f64, tuning: &StepTuning) -> f64 {
        let ramp = self.ramp_s.max(1e-9);
        let out_at = ramp + tuning.hold_test_hold_s.max(0.0);
        let s = if t < ramp {
            t / ramp
        } else if t < out_at {
            1.0
        } else {
            1.0 - (t - out_at) / ramp
        }
        .clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    }

    /// The load on the new latch the measured efforts tell (N, N m): the wrench `w`
    /// at the new end with `tau = J^T w`, by least squares; 0 when the backend
    /// reports no efforts or the pose is singular.
    pub fn latch_load(chain: &Chain, fb: &FeedbackView) -> (f64, f64) {
        let j = jacobian(chain, &fb.q);
        let Some(inverse) = (j * j.transpose()).try_inverse() else {
            return (0.0, 0.0);
        };
        let w = inverse * (j * fb.effort);
        let force = nalgebra::Vector3::new(w[0], w[1], w[2]).norm();
        let torque = nalgebra::Vector3::new(w[3], w[4], w[5]).norm();
        (force, torque)
    }

    /// One tick: the load read, the pull's share for the next setpoint, its joints.
    fn advance(
        &mut self,
        chain: &Chain,
        end: usize,
        fb: &FeedbackView,
        dt: f64,
        tuning: &StepTuning,
        rating_share: f64,
    ) -> JointVector {
        let (force, torque) = HoldTest::latch_load(chain, fb);
        self.peak_load = (self.peak_load.0.max(force), self.peak_load.1.max(torque));
        self.note_coil(fb.coil_current_ma[end]);
        let over = force > rating_share * LATCH_RATING.force_n
            || torque > rating_share * LATCH_RATING.torque_nm;
        if over && self.capped.is_none() {
            self.capped = Some(self.applied);
        }
        self.t += dt;
        let wanted = self.profile(self.t, tuning);
        self.applied = self.capped.map_or(wanted, |c| wanted.min(c));
        self.peak_applied = self.peak_applied.max(self.applied);
        self.q0 + self.pull * self.applied
    }

    /// A coil current measured during the test.
    fn note_coil(&mut self, ma: f64) {
        self.coil_min_ma = self.coil_min_ma.min(ma);
    }

    fn finished(&self, tuning: &StepTuning) -> bool {
        self.t >= self.duration(tuning)
    }

    /// How far the setpoint pulls now (m).
    pub fn pulling_m(&self) -> f64 {
        self.full_m * self.applied
    }

    /// How far the setpoint pulled at most (m).
    pub fn pulled_m(&self) -> f64 {
        self.full_m * self.peak_applied
    }
}

/// How a goal ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalEnd {
    pub goal_id: u64,
    pub outcome: OutcomeCode,
    /// Why it did not succeed ([`Abort::none`] when it did): the cause and its text.
    pub abort: Abort,
}

/// What one tick produced besides the setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickOutput {
    /// Time spent in inverse kinematics this tick (ns), 0 when none ran.
    pub ik_ns: u64,
    pub finished: Option<GoalEnd>,
    /// Set when a safety guard overrode a command this tick.
    pub guard_tripped: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct ActiveGoal {
    id: u64,
    plan: WalkPlan,
    step: usize,
    /// Set once the goal's fate is known while the arm still has to come to rest.
    ending: Option<(OutcomeCode, Abort)>,
}

/// Why a goal could not start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartRefusal {
    Busy,
    StanceChanged,
}

pub struct StepMachine {
    chains: [Chain; 2],
    limits: [JointLimits; JOINTS],
    tuning: StepTuning,
    dt: f64,
    stance: Stance,
    setpoint: JointState,
    magnet_on: [bool; 2],
    phase: Phase,
    goal: Option<ActiveGoal>,
    time_scale: f64,
    stop_requested: bool,
    /// How long a stop takes to bring the trajectory clock to zero (s).
    stop_ramp_s: f64,
    /// Whether feedback that comes late slows the present step's trajectory clock within
    /// the hold share (a step slowed for its payload: stopping its setpoint at once would
    /// brake the payload harder than the latch-load rule allows) rather than stopping it
    /// at once (any other step: the setpoint never runs more than a few periods ahead of
    /// the arm).
    late_hold_ramps: bool,
    /// Share of each acceleration limit a hold decelerates with ([`hold_share`]).
    hold_share: f64,
    base_names: Vec<Name>,
    /// Each end's newest latch and its hold test.
    latch_health: [LatchHealth; 2],
}

/// The time over which a stop slows the trajectory clock from full speed to
/// zero: at least `tuning.stop_time_s`, and long enough that the slowing
/// (joint speed over ramp time, at most the planned fraction of the velocity
/// limit) fits in the acceleration the plan leaves unused. Plans use at most
/// `joint_limit_fraction` of each limit, so the sum stays within the limit.
///
/// A step slowed for its payload (`timing_fraction` < 1) moves at up to `f sqrt(k)` of
/// each velocity limit and may load the latch only as its own `f k` share of each
/// acceleration limit does ([`hold_share`]), so its ramp is also at least
/// `v / (a sqrt(k))`: slowing from its fastest over the ramp decelerates within that share.
fn stop_ramp(limits: &[JointLimits; JOINTS], tuning: &StepTuning, timing_fraction: f64) -> f64 {
    let f = tuning.joint_limit_fraction.clamp(0.0, 0.95);
    let k = timing_fraction.clamp(SLOWEST_TIMING_FRACTION, 1.0);
    limits
        .iter()
        .map(|l| {
            let within_unused = f * l.max_velocity / ((1.0 - f) * l.max_acceleration);
            if k < 1.0 {
                within_unused.max(l.max_velocity / (l.max_acceleration * k.sqrt()))
            } else {
                within_unused
            }
        })
        .fold(tuning.stop_time_s, f64::max)
}

/// Measured joint speeds below this are an arm at rest (rad/s): a hold takes it as is.
const STILL_RAD_PER_S: f64 = 1e-3;

/// Share of each joint's acceleration limit a hold decelerates with after a step timed
/// with `timing_fraction` (1 at full speed): what the plan left unused at full speed
/// (its decelerations and the stop ramp's stay within the limit), times the payload's
/// slowing, so that a hold loads the latch as the slowed step does at most.
fn hold_share(tuning: &StepTuning, timing_fraction: f64) -> f64 {
    let f = tuning.joint_limit_fraction.clamp(0.05, 0.95);
    f * timing_fraction.clamp(0.0, 1.0)
}

impl StepMachine {
    /// Holding at `q` in `stance`, magnets on for every latched end.
    pub fn new(
        model: &ArmModel,
        world: &World,
        tuning: StepTuning,
        dt: f64,
        stance: Stance,
        q: JointVector,
    ) -> StepMachine {
        let latched = stance.latched_bases();
        StepMachine {
            chains: [
                Chain::new(model, ArmEnd::End0),
                Chain::new(model, ArmEnd::End1),
            ],
            limits: model.limits,
            tuning,
            dt,
            stance,
            setpoint: JointState::at_rest(q),
            magnet_on: [latched[0].is_some(), latched[1].is_some()],
            phase: Phase::Idle,
            goal: None,
            time_scale: 1.0,
            stop_requested: false,
            stop_ramp_s: stop_ramp(&model.limits, &tuning, 1.0),
            late_hold_ramps: false,
            hold_share: hold_share(&tuning, 1.0),
            base_names: world.bases.iter().map(|b| Name::new(&b.name)).collect(),
            latch_health: [LatchHealth::none(); 2],
        }
    }

    pub fn stance(&self) -> Stance {
        self.stance
    }
    pub fn setpoint(&self) -> &JointState {
        &self.setpoint
    }
    pub fn magnet_on(&self) -> [bool; 2] {
        self.magnet_on
    }
    pub fn is_busy(&self) -> bool {
        self.goal.is_some()
    }
    pub fn goal_id(&self) -> Option<u64> {
        self.goal.map(|g| g.id)
    }
    /// (steps done, steps in the goal).
    pub fn steps(&self) -> (usize, usize) {
        self.goal.map_or((0, 0), |g| (g.step, g.plan.len()))
    }
    /// Base the active step heads to.
    pub fn target_base(&self) -> Option<usize> {
        self.phase.step().map(|s| s.target_base)
    }

    pub fn phase_code(&self) -> PhaseCode {
        if self.stop_requested && self.goal.is_some() && self.time_scale < 1.0 {
            return PhaseCode::Stopping;
        }
        match self.phase {
            Phase::Idle => PhaseCode::Idle,
            Phase::Release { .. } => PhaseCode::Release,
            Phase::Retreat { .. } => PhaseCode::Retreat,
            Phase::Transfer { .. } => PhaseCode::Transfer,
            Phase::Approach { .. } => PhaseCode::Approach,
            Phase::Latch { .. } => PhaseCode::Latch,
            Phase::BackOff { .. } => PhaseCode::BackOff,
            // The hold test is double support's first part: both ends are latched.
            Phase::HoldTest { .. } | Phase::DoubleSupport { .. } => PhaseCode::DoubleSupport,
            Phase::SupportSwap { .. } => PhaseCode::SupportSwap,
            Phase::Decelerate { .. } => PhaseCode::Stopping,
        }
    }

    /// Progress of the active step's motion in [0, 1].
    pub fn step_progress(&self) -> f32 {
        let Some(step) = self.phase.step() else {
            return 0.0;
        };
        let retreat = step.retreat.map_or(0.0, |r| r.duration());
        let total = step.motion_duration().max(1e-9);
        let done = match &self.phase {
            Phase::Idle | Phase::Release { .. } => 0.0,
            Phase::Retreat { track, .. } => track.t,
            Phase::Transfer { t, .. } => retreat + t,
            Phase::Approach { track, .. } => retreat + step.transfer.duration() + track.t,
            Phase::BackOff { track, .. } => total - track.t,
            _ => total,
        };
        (done / total).clamp(0.0, 1.0) as f32
    }

    /// Starts a planned goal. Refused when one runs or the arm is not where the plan starts.
    pub fn start(&mut self, goal_id: u64, plan: WalkPlan) -> Result<(), StartRefusal> {
        if self.goal.is_some() {
            return Err(StartRefusal::Busy);
        }
        let first = plan.step(0).ok_or(StartRefusal::StanceChanged)?;
        let drift = (first.start_q - self.setpoint.q).amax();
        if first.before != self.stance || drift > 1e-9 {
            return Err(StartRefusal::StanceChanged);
        }
        let first = *first;
        self.goal = Some(ActiveGoal {
            id: goal_id,
            plan,
            step: 0,
            ending: None,
        });
        self.time_scale = 1.0;
        self.stop_requested = false;
        self.begin_step(first);
        Ok(())
    }

    /// Decelerate to a hold and end the goal (aborted: stopped).
    pub fn request_stop(&mut self) {
        if self.goal.is_some() {
            self.stop_requested = true;
        }
    }

    /// Ends the active goal `aborted` for `abort` (a stop with a cause: a lost or faulted
    /// backend) and decelerates to a hold as [`request_stop`](Self::request_stop) does.
    pub fn abort(&mut self, abort: Abort) {
        self.end_goal(OutcomeCode::Aborted, abort);
        self.request_stop();
    }

    /// The hold test's pull of the setpoint now (m); 0 outside a test.
    pub fn hold_pull_m(&self) -> f64 {
        match &self.phase {
            Phase::HoldTest { test, .. } => test.pulling_m(),
            _ => 0.0,
        }
    }

    /// Each end's newest latch: its time to latch and its hold test.
    pub fn latch_health(&self) -> [LatchHealth; 2] {
        self.latch_health
    }

    /// End `end` latched on `base` after `waited` s with its magnet on, its coil
    /// carrying `coil_ma`.
    fn latched_now(&mut self, end: usize, base: usize, waited: f64, coil_ma: f64) {
        let h = &mut self.latch_health[end];
        *h = LatchHealth {
            time_to_latch_s: waited,
            coil_current_ma: coil_ma,
            latches: h.latches.saturating_add(1),
            base: base as i32,
            base_name: self.base_names[base],
            ..LatchHealth::none()
        };
    }

    /// End `end`'s newest latch ended its hold test `test` with `result`.
    fn hold_tested(&mut self, end: usize, test: &HoldTest, result: HoldTestResult) {
        let h = &mut self.latch_health[end];
        h.hold_pull_m = test.pulled_m();
        (h.hold_force_n, h.hold_torque_nm) = test.peak_load;
        h.hold_coil_min_ma = test.coil_min_ma;
        h.hold_result = result as u8;
    }

    /// Holds the arm from where the backend measured it: joints `q` moving at `qd`,
    /// decelerated to rest within the hold's acceleration (the latch-load rule's, see
    /// [`hold_acceleration`](Self::hold_acceleration)), or taken at rest when still; in
    /// `stance`, with a magnet on for every latched end. Any active goal ends `aborted`
    /// for `abort`: returned here when the arm is at rest, else by the tick that
    /// brings it to rest.
    pub fn hold_at(
        &mut self,
        stance: Stance,
        q: JointVector,
        qd: JointVector,
        abort: Abort,
    ) -> Option<GoalEnd> {
        // A latch the backend reports torn during its hold test failed the test.
        let abort = match self.phase {
            Phase::HoldTest { step, test } if abort.cause == AbortCause::LatchDropped => {
                self.hold_tested(self.stance.swing().index(), &test, HoldTestResult::Failed);
                Abort::hold_test_failed(
                    self.base_names[step.target_base],
                    &test,
                    HoldTestResult::Failed,
                )
            }
            _ => abort,
        };
        self.end_goal(OutcomeCode::Aborted, abort);
        let latched = stance.latched_bases();
        self.stance = stance;
        self.magnet_on = [latched[0].is_some(), latched[1].is_some()];
        let moving = qd
            .iter()
            .any(|v| v.abs() > STILL_RAD_PER_S || !v.is_finite());
        if moving && qd.iter().all(|v| v.is_finite()) {
            self.setpoint = JointState {
                q,
                qd,
                qdd: JointVector::zeros(),
            };
            self.decelerate();
            return None;
        }
        self.setpoint = JointState::at_rest(q);
        self.phase = Phase::Idle;
        self.take_finished()
    }

    /// The deceleration a hold or an abort may use per joint (rad/s²): the share of the
    /// acceleration limit the last step was timed with (its planned joint-limit fraction,
    /// slowed for a payload by `latch_load`), so that a hold loads the support latch no
    /// more than the step it ends.
    pub fn hold_acceleration(&self) -> [f64; JOINTS] {
        let share = self.hold_share;
        self.limits.map(|l| share * l.max_acceleration)
    }

    fn begin_step(&mut self, step: StepPlan) {
        self.hold_share = hold_share(&self.tuning, step.timing_fraction);
        self.stop_ramp_s = stop_ramp(&self.limits, &self.tuning, step.timing_fraction);
        self.late_hold_ramps = step.timing_fraction < 1.0;
        self.phase = if step.retreat.is_some() {
            Phase::Release { step, waited: 0.0 }
        } else {
            Phase::Transfer { step, t: 0.0 }
        };
    }

    /// One tick on feedback that keeps up (a backend run in step with the
    /// machine): [`tick_aged`](Self::tick_aged) with fresh feedback.
    pub fn tick(&mut self, fb: &FeedbackView) -> TickOutput {
        self.tick_aged(fb, 0)
    }

    /// One tick, `fb` being `feedback_age_ns` old: advances the phase and the
    /// setpoint. The trajectory clock runs only while feedback keeps up
    /// (see [`StepTuning::feedback_late_s`]). No allocation.
    pub fn tick_aged(&mut self, fb: &FeedbackView, feedback_age_ns: u64) -> TickOutput {
        let mut out = TickOutput::default();
        let late = feedback_age_ns as f64 * 1e-9 > self.tuning.feedback_late_s;
        let slowing_for_late = late && self.late_hold_ramps && self.time_scale > 0.0;
        if late && !slowing_for_late && self.hold_for_late_feedback() {
            out.guard_tripped = self.guard_last_hold(fb);
            out.finished = self.take_finished();
            return out;
        }
        self.update_time_scale(slowing_for_late);
        let dt_traj = self.dt * self.time_scale;
        match self.phase {
            Phase::Idle => self.hold(),
            Phase::Release { step, waited } => self.tick_release(fb, step, waited),
            Phase::Retreat { track, .. }
            | Phase::Approach { track, .. }
            | Phase::BackOff { track, .. } => out.ik_ns = self.tick_track(track, dt_traj),
            Phase::Transfer { step, t } => self.tick_transfer(step, t, dt_traj),
            Phase::Latch {
                step,
                waited,
                attempts,
                energised: false,
            } => self.tick_latch_settling(fb, step, waited, attempts),
            Phase::Latch {
                step,
                waited,
                attempts,
                energised: true,
            } => self.tick_latch_energised(fb, step, waited, attempts),
            Phase::HoldTest { step, test } => self.tick_hold_test(fb, step, test),
            Phase::DoubleSupport { step, waited } => self.tick_double_support(step, waited),
            Phase::SupportSwap { step } => {
                self.hold();
                self.swap_support(step);
            }
            Phase::Decelerate { segment, t } => self.tick_decelerate(segment, t),
        }
        out.guard_tripped = self.guard_last_hold(fb);
        out.finished = self.take_finished();
        out
    }

    /// The trajectory clock's speed this tick: slowing while feedback is late on a
    /// payload-slowed step, ramping down for a stop, back up to speed otherwise.
    fn update_time_scale(&mut self, slowing_for_late: bool) {
        let ramp = self.dt / self.stop_ramp_s.max(self.dt);
        if slowing_for_late && self.is_moving() {
            self.time_scale = (self.time_scale - self.late_slowing_per_tick()).max(0.0);
        } else if self.stop_requested && self.is_moving() {
            self.time_scale = (self.time_scale - ramp).max(0.0);
        } else if !self.stop_requested && self.time_scale < 1.0 {
            // Back up to speed after feedback was late, as a stop slows.
            self.time_scale = (self.time_scale + ramp).min(1.0);
        }
    }

    /// Release: the swing end's magnet off until its latch lets go (the support must stay
    /// latched), then the retreat.
    fn tick_release(&mut self, fb: &FeedbackView, step: StepPlan, waited: f64) {
        let (support, swing) = (self.stance.support.index(), self.stance.swing().index());
        if !fb.latched[support] {
            self.magnet_on[swing] = true;
            self.abort_at_rest(Abort::support_not_latched(support));
        } else if !fb.latched[swing] {
            self.hold();
            self.next_phase_or_stop(step.retreat.map(|track| Phase::Retreat { step, track }));
        } else if waited > self.tuning.release_timeout_s {
            self.magnet_on[swing] = true;
            self.abort_at_rest(Abort::unlatch_not_confirmed(
                swing,
                self.tuning.release_timeout_s,
            ));
        } else {
            self.magnet_on[swing] = false;
            self.hold();
            self.phase = Phase::Release {
                step,
                waited: waited + self.dt,
            };
        }
    }

    /// Retreat, approach or back-off: the Cartesian track advanced by `dt_traj` and solved
    /// by IK on this tick. Returns the time IK took (ns, at least 1).
    fn tick_track(&mut self, mut track: CartesianTrack, dt_traj: f64) -> u64 {
        let chain = self.chains[self.stance.support.index()];
        let start = crate::rt::deadline_clock::monotonic_ns();
        let solved = track.advance(&chain, &self.limits, &self.setpoint.q, dt_traj, self.dt);
        let ik_ns = crate::rt::deadline_clock::monotonic_ns()
            .saturating_sub(start)
            .max(1);
        match solved {
            Ok(q) => {
                self.follow(q);
                match &mut self.phase {
                    Phase::Retreat { track: t, .. }
                    | Phase::Approach { track: t, .. }
                    | Phase::BackOff { track: t, .. } => *t = track,
                    _ => {}
                }
                if track.finished() {
                    self.segment_finished();
                } else if self.stop_requested && self.time_scale <= 0.0 {
                    self.stopped();
                }
            }
            Err(e) => {
                self.end_goal(OutcomeCode::Aborted, Abort::ik_failed(track.t, e));
                self.decelerate();
            }
        }
        ik_ns
    }

    /// Transfer: the joint-space path evaluated at its clock, scaled by the time scale.
    fn tick_transfer(&mut self, step: StepPlan, t: f64, dt_traj: f64) {
        let t = (t + dt_traj).min(step.transfer.duration());
        let s = step.transfer.eval(t);
        let k = self.time_scale;
        self.setpoint = JointState {
            q: s.q,
            qd: s.qd * k,
            qdd: s.qdd * k * k,
        };
        self.phase = Phase::Transfer { step, t };
        if t >= step.transfer.duration() {
            self.setpoint = JointState::at_rest(s.q);
            self.next_phase_or_stop(Some(Phase::Approach {
                step,
                track: step.approach,
                attempts: 0,
            }));
        } else if self.stop_requested && self.time_scale <= 0.0 {
            self.stopped();
        }
    }

    /// Latch, magnet off: the swing end settles on the plate (or the settling times out),
    /// then the magnet is energised.
    fn tick_latch_settling(
        &mut self,
        fb: &FeedbackView,
        step: StepPlan,
        waited: f64,
        attempts: u32,
    ) {
        self.hold();
        let gap = (fb.q - self.setpoint.q).amax();
        let settled =
            gap <= self.tuning.latch_settle_rad || waited >= self.tuning.latch_settle_timeout_s;
        self.phase = Phase::Latch {
            step,
            waited: if settled { 0.0 } else { waited + self.dt },
            attempts,
            energised: settled,
        };
        if self.stop_requested {
            self.stopped();
        }
    }

    /// Latch, magnet on: latched (then the hold test, or double support), failed or timed
    /// out (back off and try again, or end), or still waiting.
    fn tick_latch_energised(
        &mut self,
        fb: &FeedbackView,
        step: StepPlan,
        waited: f64,
        attempts: u32,
    ) {
        let (support, swing) = (self.stance.support.index(), self.stance.swing().index());
        self.magnet_on[swing] = true;
        self.hold();
        let failed = fb.latch_failed[swing] && waited > LATCH_FAILED_GRACE_S;
        if fb.latched[swing] {
            let coil_ma = fb.coil_current_ma[swing];
            self.latched_now(swing, step.target_base, waited, coil_ma);
            self.phase = if self.tuning.hold_test_pull_m > 0.0 {
                Phase::HoldTest {
                    step,
                    test: HoldTest::new(
                        &self.chains[support],
                        &step,
                        self.setpoint.q,
                        coil_ma,
                        &self.tuning,
                        &self.hold_acceleration(),
                    ),
                }
            } else {
                Phase::DoubleSupport { step, waited: 0.0 }
            };
        } else if failed || waited > self.tuning.latch_timeout_s {
            self.magnet_on[swing] = false;
            if self.stop_requested {
                // A stop (or a lost backend) ends here, at rest: no back-off motion.
                self.stopped();
            } else {
                self.latch_attempt_failed(step, attempts + 1);
            }
        } else {
            self.phase = Phase::Latch {
                step,
                waited: waited + self.dt,
                attempts,
                energised: true,
            };
        }
    }

    /// Hold test: the new latch pulled on while the old support holds; a latch that lets go
    /// (or whose coil cannot hold) ends the goal, one that holds goes on to double support.
    fn tick_hold_test(&mut self, fb: &FeedbackView, step: StepPlan, mut test: HoldTest) {
        let (support, swing) = (self.stance.support.index(), self.stance.swing().index());
        let failure = if !fb.latched[swing] {
            Some(HoldTestResult::Failed)
        } else if !fb.magnet_on[swing] {
            Some(HoldTestResult::CoilLow)
        } else {
            None
        };
        if let Some(result) = failure {
            // The new latch let go under the pull, or its coil cannot hold: its
            // magnet goes off, the old support (still latched: its magnet was
            // never commanded off) holds.
            test.note_coil(fb.coil_current_ma[swing]);
            self.magnet_on[swing] = false;
            self.hold();
            self.phase = Phase::Idle;
            let name = self.base_names[step.target_base];
            self.hold_tested(swing, &test, result);
            self.end_goal(
                OutcomeCode::Aborted,
                Abort::hold_test_failed(name, &test, result),
            );
            return;
        }
        let chain = self.chains[support];
        let cap = self.tuning.hold_test_rating_share.clamp(0.0, 1.0);
        let q = test.advance(&chain, swing, fb, self.dt, &self.tuning, cap);
        self.follow(q);
        if test.finished(&self.tuning) {
            self.hold_tested(swing, &test, HoldTestResult::Passed);
            self.setpoint = JointState::at_rest(test.q0);
            self.phase = Phase::DoubleSupport { step, waited: 0.0 };
        } else {
            self.phase = Phase::HoldTest { step, test };
        }
    }

    /// Double support: both ends latched for the dwell, then the support swap.
    fn tick_double_support(&mut self, step: StepPlan, waited: f64) {
        self.hold();
        self.phase = if waited >= self.tuning.double_support_dwell_s {
            Phase::SupportSwap { step }
        } else {
            Phase::DoubleSupport {
                step,
                waited: waited + self.dt,
            }
        };
    }

    /// A deceleration to rest along its joint segment, then idle.
    fn tick_decelerate(&mut self, segment: JointQuintic, t: f64) {
        let t = (t + self.dt).min(segment.duration);
        self.setpoint = segment.eval(t);
        self.phase = Phase::Decelerate { segment, t };
        if t >= segment.duration {
            self.setpoint = JointState::at_rest(self.setpoint.q);
            self.phase = Phase::Idle;
        }
    }

    /// Feedback is late: a motion holds its setpoint, at rest, its clock
    /// stopped (it ramps up again once feedback keeps up; a pending stop ends
    /// it there); a deceleration ends where it is. `true` when it did (no phase advances this tick);
    /// the waiting phases go on (their timeouts stand).
    fn hold_for_late_feedback(&mut self) -> bool {
        if self.is_moving() {
            self.time_scale = 0.0;
            self.hold();
            if self.stop_requested {
                // A stop (a lost backend's abort) ends the goal here, at rest.
                self.stopped();
            }
            return true;
        }
        if matches!(self.phase, Phase::Decelerate { .. }) {
            self.hold();
            self.phase = Phase::Idle;
            return true;
        }
        false
    }

    /// How much the trajectory clock slows in one tick while feedback is late on a
    /// payload-slowed step: as fast as the hold share allows ([`hold_acceleration`](Self::hold_acceleration)),
    /// so the setpoint comes to rest as soon as the latch-load rule lets it and runs
    /// ahead of a stalled arm by no more than that stopping distance.
    fn late_slowing_per_tick(&self) -> f64 {
        let allowed = self.hold_acceleration();
        let k = self.time_scale.max(f64::EPSILON);
        (0..JOINTS)
            .filter_map(|j| {
                let path_speed = self.setpoint.qd[j].abs() / k;
                (path_speed > STILL_RAD_PER_S).then(|| self.dt * allowed[j] / path_speed)
            })
            .fold(1.0, f64::min)
    }

    fn is_moving(&self) -> bool {
        matches!(
            self.phase,
            Phase::Retreat { .. }
                | Phase::Transfer { .. }
                | Phase::Approach { .. }
                | Phase::BackOff { .. }
        )
    }

    fn hold(&mut self) {
        self.setpoint = JointState::at_rest(self.setpoint.q);
    }

    /// Takes a new IK position; velocity and acceleration by finite differences.
    fn follow(&mut self, q: JointVector) {
        let qd = (q - self.setpoint.q) / self.dt;
        let qdd = (qd - self.setpoint.qd) / self.dt;
        self.setpoint = JointState { q, qd, qdd };
    }

    /// The Cartesian segment of the present phase reached its end.
    fn segment_finished(&mut self) {
        match self.phase {
            Phase::Retreat { step, .. } => {
                self.next_phase_or_stop(Some(Phase::Transfer { step, t: 0.0 }))
            }
            Phase::Approach { step, attempts, .. } => {
                self.hold();
                self.phase = Phase::Latch {
                    step,
                    waited: 0.0,
                    attempts,
                    energised: false,
                };
            }
            Phase::BackOff { step, attempts, .. } => {
                // Backed off to the pre-approach pose.
                self.hold();
                let ending = self.goal.and_then(|g| g.ending).is_some();
                if ending {
                    self.phase = Phase::Idle;
                } else {
                    self.next_phase_or_stop(Some(Phase::Approach {
                        step,
                        track: step.approach,
                        attempts,
                    }));
                }
            }
            _ => {}
        }
    }

    /// Latch attempt `attempts` of `step` failed: back off (to try again, or to end).
    fn latch_attempt_failed(&mut self, step: StepPlan, attempts: u32) {
        if attempts >= self.tuning.latch_attempts {
            let name = self.base_names[step.target_base];
            self.end_goal(
                OutcomeCode::Aborted,
                Abort::latch_not_confirmed(name, attempts),
            );
        }
        self.phase = Phase::BackOff {
            step,
            track: step.approach.reversed(),
            attempts,
        };
    }

    fn swap_support(&mut self, step: StepPlan) {
        self.stance = step.after;
        let Some(goal) = self.goal.as_mut() else {
            // A step's phases exist only under a goal; without one there is nothing to go on with.
            self.phase = Phase::Idle;
            return;
        };
        goal.step += 1;
        let (done, total) = (goal.step, goal.plan.len());
        let next = goal.plan.step(done).copied();
        if done >= total {
            self.phase = Phase::Idle;
            self.end_goal(OutcomeCode::Succeeded, Abort::none());
        } else if self.stop_requested {
            self.phase = Phase::Idle;
            self.end_goal(OutcomeCode::Aborted, Abort::stopped_after(done, total));
        } else if let Some(next) = next {
            self.begin_step(next);
        } else {
            self.phase = Phase::Idle;
            self.end_goal(OutcomeCode::Aborted, Abort::no_plan(done + 1, total));
        }
    }

    /// Enters `next` unless a stop is pending, in which case the goal ends here, at rest.
    fn next_phase_or_stop(&mut self, next: Option<Phase>) {
        if self.stop_requested {
            self.stopped();
        } else if let Some(p) = next {
            self.phase = p;
        }
    }

    fn stopped(&mut self) {
        self.abort_at_rest(Abort::stopped());
    }

    fn abort_at_rest(&mut self, abort: Abort) {
        self.hold();
        self.phase = Phase::Idle;
        self.end_goal(OutcomeCode::Aborted, abort);
    }

    /// An emergency stop (category 1), whatever the phase: the goal ends `aborted` with
    /// `abort`, and every joint decelerates from the present setpoint at its full
    /// acceleration limit (not the hold's share) to rest; the machine is then idle.
    /// The magnets are the caller's ([`set_magnets`](Self::set_magnets)).
    pub fn emergency_stop(&mut self, abort: Abort) {
        self.end_goal(OutcomeCode::Aborted, abort);
        let full = self.limits.map(|l| l.max_acceleration);
        self.decelerate_within(full);
    }

    /// A jog's setpoint, taken only while no goal runs and the machine is idle (the
    /// jog never touches a magnet). `false` when refused.
    pub fn jog_to(&mut self, setpoint: JointState) -> bool {
        if self.goal.is_some() || !matches!(self.phase, Phase::Idle) {
            return false;
        }
        self.setpoint = setpoint;
        true
    }

    /// From the setpoint at rest to rest at `q`, within 80 % of each joint's velocity and
    /// acceleration limits (a quintic), with no goal running: the emergency stop's
    /// settling onto joints a backend stopped by itself.
    pub fn glide_to(&mut self, q: &JointVector) {
        if self.goal.is_some() {
            return;
        }
        let from = JointState::at_rest(self.setpoint.q);
        let mut duration: f64 = 2.0 * self.dt;
        for (j, l) in self.limits.iter().enumerate() {
            let d = (q[j] - from.q[j]).abs();
            duration = duration
                .max(VELOCITY_PEAK * d / (0.8 * l.max_velocity))
                .max((ACCELERATION_PEAK * d / (0.8 * l.max_acceleration)).sqrt());
        }
        let segment = JointQuintic::with_duration(&from, &JointState::at_rest(*q), duration);
        self.phase = Phase::Decelerate { segment, t: 0.0 };
    }

    /// Commands the magnets as given, through the release guard. For an emergency
    /// stop, which keeps a magnet on exactly where the backend reports a latch.
    pub fn set_magnets(&mut self, on: [bool; 2], latched: [bool; 2]) {
        self.magnet_on = guard_last_hold(latched, on).0;
    }

    /// From the present setpoint to rest within the hold's acceleration.
    fn decelerate(&mut self) {
        self.decelerate_within(self.hold_acceleration());
    }

    /// From the present setpoint to rest within `acceleration` per joint.
    fn decelerate_within(&mut self, acceleration: [f64; JOINTS]) {
        let s = self.setpoint;
        let mut duration: f64 = 2.0 * self.dt;
        let mut end = s.q;
        // The velocity falls along the quintic's smoothstep, whose steepest slope is
        // VELOCITY_PEAK times the mean: the deceleration peaks at VELOCITY_PEAK * |qd| / T.
        for (qd, a) in s.qd.iter().zip(acceleration) {
            duration = duration.max(VELOCITY_PEAK * qd.abs() / a.max(1e-9));
        }
        for i in 0..JOINTS {
            end[i] += 0.5 * s.qd[i] * duration;
        }
        let segment = JointQuintic::with_duration(&s, &JointState::at_rest(end), duration);
        self.phase = Phase::Decelerate { segment, t: 0.0 };
    }

    /// Records the goal's outcome (the first one wins); it is reported once the phase is idle.
    fn end_goal(&mut self, outcome: OutcomeCode, abort: Abort) {
        if let Some(g) = self.goal.as_mut() {
            if g.ending.is_none() {
                g.ending = Some((outcome, abort));
            }
        }
    }

    fn take_finished(&mut self) -> Option<GoalEnd> {
        if !matches!(self.phase, Phase::Idle) {
            return None;
        }
        let g = self.goal.take()?;
        self.stop_requested = false;
        self.time_scale = 1.0;
        let (outcome, abort) = g
            .ending
            .unwrap_or((OutcomeCode::Aborted, Abort::no_outcome()));
        Some(GoalEnd {
            goal_id: g.id,
            outcome,
            abort,
        })
    }

    /// Never release the last hold (see [`guard_last_hold`]).
    fn guard_last_hold(&mut self, fb: &FeedbackView) -> bool {
        let (magnets, tripped) = guard_last_hold(fb.latched, self.magnet_on);
        self.magnet_on = magnets;
        tripped
    }
}

/// The release guard: a magnet may be off on a latched end only while the
/// other end is confirmed latched. Returns the magnets to command and whether
/// the guard overrode any. The machine applies it on every tick; the model in
/// `verification/` applies this very function.
pub fn guard_last_hold(latched: [bool; 2], magnet_on: [bool; 2]) -> ([bool; 2], bool) {
    let mut magnets = magnet_on;
    let mut tripped = false;
    for end in [ArmEnd::End0, ArmEnd::End1] {
        let e = end.index();
        let o = end.other().index();
        if latched[e] && !magnets[e] && !latched[o] {
            magnets[e] = true;
            tripped = true;
        }
    }
    (magnets, tripped)
}
