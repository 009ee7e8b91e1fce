//! A randomized soak over the real [`StepMachine`] and the real
//! [`KinematicBackend`], in-process and tick by tick on a simulated clock.
//!
//! One sequence: a fresh machine and backend at the world's start, then a few
//! random commands (a step to a random base, a walk, a stop at a random tick,
//! a goal sent while one runs) with random faults injected on the way (latch
//! failure, backend silence, a magnet drop reported by the backend, refused
//! setpoints, feedback from a new backend incarnation). Every feedback and
//! every tick go through the daemon's real [`Supervisor`], and its decisions
//! are carried out on the machine as `control_loop.rs` does (abort, or hold at
//! the measured joints). The invariants are checked on every tick; a breach is
//! counted, never panics.
use crate::phase_table::transition_allowed;
use inchworm_backend::{
    feedback_from, ActiveDriver, BackendIdentity, BackendSetup, Driver, MeasuredState,
    SimulatorQueries,
};
use inchworm_daemon::r#loop::step_machine::{FeedbackView, GoalEnd, StepMachine};
use inchworm_daemon::r#loop::supervision::{Action, GoalActivity, Supervisor};
use inchworm_daemon::DaemonConfig;
use inchworm_kinematics::{ArmModel, JointVector, World, JOINTS};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{Planner, WalkPlan};
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::{AbortCause, Feedback, OutcomeCode, PhaseCode, Setpoint, SetpointVerdict};
use inchworm_sim::{KinematicArm, KinematicBackend};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::collections::{BTreeMap, HashMap};

/// The control period of the soak (armd's default rate, 1 kHz).
pub const DT: f64 = 1e-3;
/// Most ticks one command may run before the soak calls its goal hung.
const COMMAND_TICK_LIMIT: u64 = 60_000;

/// What the soak injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FaultKind {
    /// The backend's world has the target base moved out of the capture envelope.
    LatchFailure,
    /// The backend neither reads nor answers for a while.
    BackendSilence,
    /// The backend reports a latched end as unlatched for a while.
    MagnetDrop,
    /// The backend refuses every setpoint for a while (the arm holds).
    RefusedSetpoints,
    /// The backend restarts at the world's start: a new incarnation answers.
    NewIncarnation,
}

/// What the soak checks on every tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Violation {
    /// The backend has neither end latched.
    BothEndsFree,
    /// A latched end's magnet commanded off while the other end was not latched.
    UnlatchWithoutOtherLatched,
    /// A goal reported a second outcome.
    SecondOutcome,
    /// An accepted goal never ended.
    GoalWithoutOutcome,
    /// A joint setpoint moved more than its velocity limit allows in one tick.
    SetpointJump,
    /// A non-finite setpoint.
    NonFiniteSetpoint,
    /// A phase change the model in `step_model.rs` does not have.
    TransitionOutsideModel,
    /// A motion phase entered (or a goal started) without live feedback.
    MotionStartedWithoutFeedback,
    /// The setpoint still moving long after the backend was declared lost.
    MotionWithoutFeedback,
}

/// Figures of a soak run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SoakFigures {
    pub sequences: u64,
    pub ticks: u64,
    pub commands: u64,
    pub goals_accepted: u64,
    /// Commands the planner refused (unknown reach, occupied base, ...): no goal.
    pub refused_by_planner: u64,
    /// Goals the machine refused to start (busy, or the arm moved since planning).
    pub refused_at_start: u64,
    pub faults: BTreeMap<FaultKind, u64>,
    /// Outcomes of accepted goals by kind and reason (the reason's words before any number).
    pub outcomes: BTreeMap<String, u64>,
    pub violations: BTreeMap<Violation, u64>,
    /// The first few violations, with seed and tick, to replay them.
    pub first_violations: Vec<String>,
    pub guard_trips: u64,
    /// Ticks on which supervision held the arm at its measured joints (a resync).
    pub resync_holds: u64,
    /// Ticks the setpoint moved (decelerating) after the backend was declared lost.
    pub ticks_moving_without_feedback: u64,
    /// Largest measured-versus-commanded joint gap seen (rad).
    pub max_tracking_gap: f64,
    /// Distinct phase changes seen, `from -> to`.
    pub transitions: BTreeMap<(u8, u8), u64>,
}

impl SoakFigures {
    pub fn violation_count(&self) -> u64 {
        self.violations.values().sum()
    }

    pub fn merge(&mut self, other: SoakFigures) {
        self.sequences += other.sequences;
        self.ticks += other.ticks;
        self.commands += other.commands;
        self.goals_accepted += other.goals_accepted;
        self.refused_by_planner += other.refused_by_planner;
        self.refused_at_start += other.refused_at_start;
        for (k, v) in other.faults {
            *self.faults.entry(k).or_default() += v;
        }
        for (k, v) in other.outcomes {
            *self.outcomes.entry(k).or_default() += v;
        }
        for (k, v) in other.violations {
            *self.violations.entry(k).or_default() += v;
        }
        for v in other.first_violations {
            if self.first_violations.len() < 10 {
                self.first_violations.push(v);
            }
        }
        self.guard_trips += other.guard_trips;
        self.resync_holds += other.resync_holds;
        self.ticks_moving_without_feedback += other.ticks_moving_without_feedback;
        self.max_tracking_gap = self.max_tracking_gap.max(other.max_tracking_gap);
        for (k, v) in other.transitions {
            *self.transitions.entry(k).or_default() += v;
        }
    }
}

/// How long after the backend is declared lost the setpoint may still move: the
/// longest deceleration (a stop, or the joint-space stop after an IK failure).
const BLIND_DECELERATION_TICKS: u64 = 1_300;

/// A fault scheduled on the ticks of one command.
#[derive(Debug, Clone, Copy)]
struct ScheduledFault {
    kind: FaultKind,
    at: u64,
    ticks: u64,
    end: usize,
}

/// The parts every sequence shares (model, world, plans already made).
pub struct Soak {
    model: ArmModel,
    world: World,
    tuning: StepTuning,
    config: DaemonConfig,
    /// Plans keyed by (stance, joints, targets): the soak revisits a few states often.
    plans: HashMap<Vec<u64>, Option<WalkPlan>>,
}

fn plan_key(stance: &Stance, q: &JointVector, targets: &[usize]) -> Vec<u64> {
    let mut key = vec![
        stance.support.index() as u64,
        stance.support_base as u64,
        stance.support_roll.to_bits(),
        stance.swing_base.map_or(u64::MAX, |b| b as u64),
    ];
    key.extend(q.iter().map(|v| v.to_bits()));
    key.extend(targets.iter().map(|&t| t as u64));
    key
}

/// The machine's view of a feedback, as the loop makes it.
fn view_of(fb: &Feedback) -> FeedbackView {
    FeedbackView {
        latched: [fb.is_latched(0), fb.is_latched(1)],
        latch_failed: [fb.latch_failed[0] != 0, fb.latch_failed[1] != 0],
        q: JointVector::from_column_slice(&fb.q),
        effort: JointVector::from_column_slice(&fb.effort),
    }
}

/// Carries out a supervision decision on the machine, as the loop's `act` does.
/// Returns the goal end a hold produced, and whether the arm was held at its measured joints.
fn act(action: Action, machine: &mut StepMachine) -> (Option<GoalEnd>, bool) {
    match action {
        Action::Nothing => (None, false),
        Action::Abort(abort) => {
            machine.abort(abort);
            (None, false)
        }
        Action::HoldAt {
            stance,
            q,
            qd,
            abort,
        } => (machine.hold_at(stance, q, qd, abort), true),
    }
}

/// A goal's start moves the machine out of the loop's tick (Idle -> the step's
/// first phase): count it and make it the phase the next tick is judged from.
fn record_start(f: &mut SoakFigures, previous: PhaseCode, now: PhaseCode) -> PhaseCode {
    *f.transitions
        .entry((previous as u8, now as u8))
        .or_default() += 1;
    now
}

fn starts_motion(from: PhaseCode, to: PhaseCode) -> bool {
    from != to
        && matches!(
            to,
            PhaseCode::Release
                | PhaseCode::Retreat
                | PhaseCode::Transfer
                | PhaseCode::Approach
                | PhaseCode::BackOff
        )
}

/// The outcome's label: kind, and the reason's leading words (numbers cut).
/// `outcome` alone, or `outcome: cause` (the cause's wire name, never its words).
fn outcome_label(outcome: OutcomeCode, cause: AbortCause) -> String {
    if cause == AbortCause::None {
        outcome.name().to_string()
    } else {
        format!("{}: {}", outcome.name(), cause.name())
    }
}

impl Soak {
    pub fn new(model: ArmModel, world: World) -> Soak {
        let config = DaemonConfig::new("soak", model.clone(), world.clone());
        Soak {
            tuning: config.tuning,
            config,
            model,
            world,
            plans: HashMap::new(),
        }
    }

    /// The built-in arm and station.
    pub fn default_presets() -> Soak {
        Soak::new(
            ArmModel::preset("default").expect("the default arm"),
            World::preset("default").expect("the default world"),
        )
    }

    fn plan(&mut self, stance: Stance, q: JointVector, targets: &[usize]) -> Option<WalkPlan> {
        let key = plan_key(&stance, &q, targets);
        if let Some(p) = self.plans.get(&key) {
            return *p;
        }
        let planner = Planner {
            model: &self.model,
            world: &self.world,
            tuning: &self.tuning,
            dt: DT,
        };
        let plan = planner.plan_walk(stance, q, targets).ok();
        if self.plans.len() < 10_000 {
            self.plans.insert(key, plan);
        }
        plan
    }

    fn backend(&self, world: &World, now_ns: u64) -> ActiveDriver<KinematicArm> {
        Driver::new(KinematicBackend::new())
            .start(
                BackendSetup::at_world_start(self.model.clone(), world.clone()),
                now_ns,
            )
            .expect("the kinematic backend configures and activates")
    }

    /// Runs one sequence from `seed` and returns its figures.
    pub fn run_sequence(&mut self, seed: u64) -> SoakFigures {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut f = SoakFigures {
            sequences: 1,
            ..SoakFigures::default()
        };
        let bases = self.world.bases.len();

        // A latch failure is a base the backend sees out of the capture envelope.
        let mut sim_world = self.world.clone();
        if rng.random_bool(0.15) {
            let moved = rng.random_range(1..bases);
            let tol = self.world.envelope.position_tolerance;
            let b = &mut sim_world.bases[moved];
            let sideways = b
                .axis
                .cross(&nalgebra::Vector3::new(0.3, 0.5, 0.8))
                .normalize();
            b.position += sideways * (rng.random_range(1.5..4.0) * tol);
            *f.faults.entry(FaultKind::LatchFailure).or_default() += 1;
        }

        let stance = Stance::initial(&self.world);
        let q0 = JointVector::from_column_slice(&self.world.home);
        let mut machine = StepMachine::new(&self.model, &self.world, self.tuning, DT, stance, q0);
        let mut now_ns = 0u64;
        let mut backend = self.backend(&sim_world, now_ns);
        let mut incarnation = 1u64;
        let fingerprints = self.config.fingerprints();
        // The backend's answer to the last setpoint, as armsim sends it.
        let answer =
            |m: &MeasuredState, seq: u64, verdict: SetpointVerdict, incarnation: u64, now: u64| {
                let identity = BackendIdentity {
                    incarnation,
                    setup_fingerprint: fingerprints.setup,
                    arm_fingerprint: fingerprints.arm,
                    world_fingerprint: fingerprints.world,
                };
                feedback_from(m, identity, seq, now, now, verdict)
            };
        let mut measured = backend.read();
        let mut feedback = answer(&measured, 0, SetpointVerdict::Applied, incarnation, now_ns);
        let mut view = view_of(&feedback);
        let mut supervisor = Supervisor::new(
            &self.model,
            &self.world,
            self.config.feedback_timeout_s,
            fingerprints,
            &feedback,
            now_ns,
        );
        let mut lost_since: Option<u64> = None;
        let mut tick = 0u64;
        let mut previous_q = machine.setpoint().q;
        let mut previous_phase = machine.phase_code();
        let mut outcomes_of: HashMap<u64, u32> = HashMap::new();
        let mut next_goal_id = 1u64;

        let commands = rng.random_range(1..=4);
        for _ in 0..commands {
            f.commands += 1;
            // The command: one step, or a walk of two.
            let targets: Vec<usize> = if rng.random_bool(0.7) {
                vec![rng.random_range(0..bases)]
            } else {
                vec![rng.random_range(0..bases), rng.random_range(0..bases)]
            };
            let Some(plan) = self.plan(machine.stance(), machine.setpoint().q, &targets) else {
                f.refused_by_planner += 1;
                continue;
            };
            let goal_id = next_goal_id;
            next_goal_id += 1;
            if supervisor.refusal().is_some() || machine.start(goal_id, plan).is_err() {
                f.refused_at_start += 1;
                continue;
            }
            previous_phase = record_start(&mut f, previous_phase, machine.phase_code());
            f.goals_accepted += 1;
            outcomes_of.insert(goal_id, 0);

            let stop_at = rng.random_bool(0.3).then(|| rng.random_range(1..12_000u64));
            let second_goal_at = rng.random_bool(0.1).then(|| rng.random_range(1..5_000u64));
            let fault = rng.random_bool(0.5).then(|| {
                let kind = match rng.random_range(0..4) {
                    0 => FaultKind::BackendSilence,
                    1 => FaultKind::MagnetDrop,
                    2 => FaultKind::RefusedSetpoints,
                    _ => FaultKind::NewIncarnation,
                };
                let ticks = match kind {
                    FaultKind::BackendSilence => rng.random_range(10..1_500),
                    _ => rng.random_range(1..400),
                };
                ScheduledFault {
                    kind,
                    at: rng.random_range(1..12_000),
                    ticks,
                    end: rng.random_range(0..2),
                }
            });
            let mut fault_counted = false;

            let mut t = 0u64;
            loop {
                t += 1;
                tick += 1;
                if t > COMMAND_TICK_LIMIT {
                    break;
                }
                if Some(t) == stop_at {
                    machine.request_stop();
                }
                if Some(t) == second_goal_at {
                    // A goal while one runs: the machine must refuse it (no outcome from it).
                    if let Some(p) = self.plan(machine.stance(), machine.setpoint().q, &targets) {
                        if supervisor.refusal().is_some() || machine.start(next_goal_id, p).is_err()
                        {
                            f.refused_at_start += 1;
                        } else {
                            // Accepted because the first goal had already ended.
                            previous_phase =
                                record_start(&mut f, previous_phase, machine.phase_code());
                            f.goals_accepted += 1;
                            outcomes_of.insert(next_goal_id, 0);
                        }
                        next_goal_id += 1;
                    }
                }
                let active = fault.filter(|x| t >= x.at && t < x.at + x.ticks);
                if let Some(x) = active {
                    if !fault_counted {
                        fault_counted = true;
                        *f.faults.entry(x.kind).or_default() += 1;
                    }
                }
                let silent = active.is_some_and(|x| x.kind == FaultKind::BackendSilence);

                // The loop: the newest feedback through supervision (none while silent),
                // then supervision's tick, then the machine's.
                let mut ends: [Option<GoalEnd>; 2] = [None, None];
                let mut held = false;
                if !silent {
                    if let Some(x) = active.filter(|x| x.kind == FaultKind::MagnetDrop) {
                        feedback.latched[x.end] = 0;
                        feedback.latched_base[x.end] = -1;
                    }
                    view = view_of(&feedback);
                    let action = supervisor.on_feedback(
                        &feedback,
                        now_ns,
                        machine.stance(),
                        &machine.setpoint().q,
                        GoalActivity::of(machine.is_busy()),
                    );
                    let (end, h) = act(action, &mut machine);
                    ends[0] = end;
                    held |= h;
                }
                let (end, h) = act(supervisor.on_tick(now_ns), &mut machine);
                ends[1] = end;
                held |= h;
                if held {
                    f.resync_holds += 1;
                    previous_q = machine.setpoint().q;
                    previous_phase = machine.phase_code();
                }
                let alive = supervisor.alive();
                if alive {
                    lost_since = None;
                } else if lost_since.is_none() {
                    lost_since = Some(tick);
                }

                let out = machine.tick(&view);
                f.guard_trips += out.guard_tripped as u64;
                let s = *machine.setpoint();
                let magnets = machine.magnet_on();

                // Invariants on the daemon's commands.
                let breach_with = |v: Violation, f: &mut SoakFigures, detail: &str| {
                    *f.violations.entry(v).or_default() += 1;
                    if f.first_violations.len() < 10 {
                        f.first_violations
                            .push(format!("seed {seed} tick {tick}: {v:?} {detail}"));
                    }
                };
                let breach = |v: Violation, f: &mut SoakFigures| breach_with(v, f, "");
                for (end, &on) in magnets.iter().enumerate() {
                    if view.latched[end] && !on && !view.latched[1 - end] {
                        breach(Violation::UnlatchWithoutOtherLatched, &mut f);
                    }
                }
                for j in 0..JOINTS {
                    let limit = self.model.limits[j].max_velocity * DT * (1.0 + 1e-6) + 1e-12;
                    if !(s.q[j].is_finite() && s.qd[j].is_finite() && s.qdd[j].is_finite()) {
                        breach(Violation::NonFiniteSetpoint, &mut f);
                    } else if (s.q[j] - previous_q[j]).abs() > limit {
                        breach(Violation::SetpointJump, &mut f);
                    }
                }
                let moved = (s.q - previous_q).amax() > 0.0;
                if let Some(since) = lost_since.filter(|_| moved) {
                    f.ticks_moving_without_feedback += 1;
                    if tick - since > BLIND_DECELERATION_TICKS {
                        breach(Violation::MotionWithoutFeedback, &mut f);
                    }
                }
                previous_q = s.q;
                let phase = machine.phase_code();
                let change = format!("{:?} -> {:?}", previous_phase, phase);
                if !alive && starts_motion(previous_phase, phase) {
                    breach_with(Violation::MotionStartedWithoutFeedback, &mut f, &change);
                }
                if phase != previous_phase {
                    *f.transitions
                        .entry((previous_phase as u8, phase as u8))
                        .or_default() += 1;
                    if !transition_allowed(previous_phase, phase) {
                        breach_with(Violation::TransitionOutsideModel, &mut f, &change);
                    }
                    previous_phase = phase;
                }
                for end in ends.into_iter().chain([out.finished]).flatten() {
                    let n = outcomes_of.entry(end.goal_id).or_default();
                    *n += 1;
                    if *n > 1 {
                        breach(Violation::SecondOutcome, &mut f);
                    } else {
                        *f.outcomes
                            .entry(outcome_label(end.outcome, end.abort.cause))
                            .or_default() += 1;
                    }
                }

                // The backend: a new incarnation, a refused or applied setpoint, a read.
                now_ns += (DT * 1e9) as u64;
                if active.is_some_and(|x| x.kind == FaultKind::NewIncarnation && t == x.at) {
                    backend = self.backend(&sim_world, now_ns);
                    incarnation += 1;
                }
                if !silent {
                    let mut sp =
                        Setpoint::new(tick, now_ns, s.q.into(), s.qd.into(), s.qdd.into(), magnets);
                    if active.is_some_and(|x| x.kind == FaultKind::RefusedSetpoints) {
                        sp.version = sp.version.wrapping_add(1);
                    }
                    let verdict = backend
                        .apply(&sp, now_ns)
                        .expect("the backend takes a write");
                    measured = backend.read();
                    feedback = answer(&measured, tick, verdict, incarnation, now_ns);
                } else {
                    // A silent backend is a hung one: it neither moves nor answers.
                }
                if !(measured.ends[0].is_latched() || measured.ends[1].is_latched())
                    || backend.backend().free_floating()
                {
                    breach(Violation::BothEndsFree, &mut f);
                }
                let gap = (measured.q - s.q).amax();
                f.max_tracking_gap = f.max_tracking_gap.max(gap);

                if !machine.is_busy() && t > fault.map_or(0, |x| x.at + x.ticks) {
                    break;
                }
            }
        }
        for (&id, &n) in &outcomes_of {
            if n == 0 {
                *f.violations
                    .entry(Violation::GoalWithoutOutcome)
                    .or_default() += 1;
                if f.first_violations.len() < 10 {
                    f.first_violations
                        .push(format!("seed {seed}: goal {id} has no outcome"));
                }
            }
        }
        f.ticks = tick;
        f
    }

    /// Runs `count` sequences from seeds `first_seed..`.
    pub fn run(&mut self, first_seed: u64, count: u64) -> SoakFigures {
        let mut all = SoakFigures::default();
        for seed in first_seed..first_seed + count {
            all.merge(self.run_sequence(seed));
        }
        all
    }
}
