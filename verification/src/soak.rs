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
    feedback_from, ActiveDriver, BackendIdentity, MeasuredState, SimulatorQueries,
};
use inchworm_daemon::r#loop::step_machine::{FeedbackView, GoalEnd, StepMachine};
use inchworm_daemon::r#loop::supervision::{Action, GoalActivity, SetupFingerprints, Supervisor};
use inchworm_daemon::DaemonConfig;
use inchworm_hosting::{active_driver, StationSpec};
use inchworm_kinematics::{ArmModel, JointState, JointVector, World, JOINTS};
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
        let config = StationSpec::new("soak", model.clone(), world.clone()).daemon_config();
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
        active_driver(KinematicBackend::new(), &self.model, world, now_ns)
            .expect("the kinematic backend configures and activates")
    }

    /// Runs one sequence from `seed` and returns its figures.
    pub fn run_sequence(&mut self, seed: u64) -> SoakFigures {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut f = SoakFigures {
            sequences: 1,
            ..SoakFigures::default()
        };
        let sim_world = self.backend_world(&mut rng, &mut f);
        let mut run = Sequence::start(self, seed, sim_world, f);
        let commands = rng.random_range(1..=4);
        for _ in 0..commands {
            run.command(self, &mut rng);
        }
        run.finish()
    }

    /// The world the backend sees: the soak's, or (a latch failure) with one
    /// base moved sideways out of the capture envelope.
    fn backend_world(&self, rng: &mut StdRng, f: &mut SoakFigures) -> World {
        let mut sim_world = self.world.clone();
        if rng.random_bool(0.15) {
            let moved = rng.random_range(1..self.world.bases.len());
            let tol = self.world.envelope.position_tolerance;
            let b = &mut sim_world.bases[moved];
            let sideways = b
                .axis
                .cross(&nalgebra::Vector3::new(0.3, 0.5, 0.8))
                .normalize();
            b.position += sideways * (rng.random_range(1.5..4.0) * tol);
            *f.faults.entry(FaultKind::LatchFailure).or_default() += 1;
        }
        sim_world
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

/// One command's random draws: its targets (one step, or a walk of two), a
/// stop at a tick, a second goal sent while it runs, a fault on its ticks.
struct Command {
    targets: Vec<usize>,
    stop_at: Option<u64>,
    second_goal_at: Option<u64>,
    fault: Option<ScheduledFault>,
    fault_counted: bool,
}

impl Command {
    /// The targets, drawn before the goal is planned.
    fn draw_targets(rng: &mut StdRng, bases: usize) -> Vec<usize> {
        if rng.random_bool(0.7) {
            vec![rng.random_range(0..bases)]
        } else {
            vec![rng.random_range(0..bases), rng.random_range(0..bases)]
        }
    }

    /// The rest, drawn once the goal is accepted.
    fn draw(rng: &mut StdRng, targets: Vec<usize>) -> Command {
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
        Command {
            targets,
            stop_at,
            second_goal_at,
            fault,
            fault_counted: false,
        }
    }

    /// The fault active at the command's tick `t`, counted in `f` the first time.
    fn active_fault(&mut self, t: u64, f: &mut SoakFigures) -> Option<ScheduledFault> {
        let active = self.fault.filter(|x| t >= x.at && t < x.at + x.ticks);
        if let Some(x) = active {
            if !self.fault_counted {
                self.fault_counted = true;
                *f.faults.entry(x.kind).or_default() += 1;
            }
        }
        active
    }

    /// Whether the command is over at its tick `t`: the goal ended and the fault passed.
    fn over(&self, t: u64, machine: &StepMachine) -> bool {
        !machine.is_busy() && t > self.fault.map_or(0, |x| x.at + x.ticks)
    }
}

/// One sequence as it runs: the daemon's side (machine, supervisor), the
/// backend, the newest feedback, and what the invariants remember between
/// ticks.
struct Sequence {
    seed: u64,
    f: SoakFigures,
    sim_world: World,
    fingerprints: SetupFingerprints,
    machine: StepMachine,
    supervisor: Supervisor,
    backend: ActiveDriver<KinematicArm>,
    incarnation: u64,
    now_ns: u64,
    measured: MeasuredState,
    feedback: Feedback,
    view: FeedbackView,
    lost_since: Option<u64>,
    tick: u64,
    previous_q: JointVector,
    previous_phase: PhaseCode,
    outcomes_of: HashMap<u64, u32>,
    next_goal_id: u64,
}

impl Sequence {
    /// A fresh machine and backend at the world's start, and the backend's first answer.
    fn start(soak: &Soak, seed: u64, sim_world: World, f: SoakFigures) -> Sequence {
        let stance = Stance::initial(&soak.world);
        let q0 = JointVector::from_column_slice(&soak.world.home);
        let machine = StepMachine::new(&soak.model, &soak.world, soak.tuning, DT, stance, q0);
        let now_ns = 0u64;
        let backend = soak.backend(&sim_world, now_ns);
        let incarnation = 1u64;
        let fingerprints = soak.config.fingerprints();
        let measured = backend.read();
        let feedback = answer(
            &measured,
            fingerprints,
            0,
            SetpointVerdict::Applied,
            incarnation,
            now_ns,
        );
        let view = FeedbackView::of(&feedback);
        let supervisor = Supervisor::new(
            &soak.model,
            &soak.world,
            soak.config.feedback_timeout_s,
            fingerprints,
            &feedback,
            now_ns,
        );
        let previous_q = machine.setpoint().q;
        let previous_phase = machine.phase_code();
        Sequence {
            seed,
            f,
            sim_world,
            fingerprints,
            machine,
            supervisor,
            backend,
            incarnation,
            now_ns,
            measured,
            feedback,
            view,
            lost_since: None,
            tick: 0,
            previous_q,
            previous_phase,
            outcomes_of: HashMap::new(),
            next_goal_id: 1,
        }
    }

    /// One random command: planned, started, then run tick by tick until its
    /// goal and its fault are over (or it hangs past the limit).
    fn command(&mut self, soak: &mut Soak, rng: &mut StdRng) {
        self.f.commands += 1;
        let targets = Command::draw_targets(rng, soak.world.bases.len());
        let Some(plan) = soak.plan(self.machine.stance(), self.machine.setpoint().q, &targets)
        else {
            self.f.refused_by_planner += 1;
            return;
        };
        let goal_id = self.next_goal_id;
        self.next_goal_id += 1;
        if self.supervisor.refusal().is_some() || self.machine.start(goal_id, plan).is_err() {
            self.f.refused_at_start += 1;
            return;
        }
        self.accepted(goal_id);
        let mut command = Command::draw(rng, targets);
        let mut t = 0u64;
        loop {
            t += 1;
            self.tick += 1;
            if t > COMMAND_TICK_LIMIT {
                break;
            }
            if self.tick_once(soak, &mut command, t) {
                break;
            }
        }
    }

    /// A goal the machine started: counted, awaiting its one outcome.
    fn accepted(&mut self, goal_id: u64) {
        self.previous_phase =
            record_start(&mut self.f, self.previous_phase, self.machine.phase_code());
        self.f.goals_accepted += 1;
        self.outcomes_of.insert(goal_id, 0);
    }

    /// A goal while one runs: the machine must refuse it (no outcome from it).
    fn second_goal(&mut self, soak: &mut Soak, targets: &[usize]) {
        let Some(p) = soak.plan(self.machine.stance(), self.machine.setpoint().q, targets) else {
            return;
        };
        if self.supervisor.refusal().is_some() || self.machine.start(self.next_goal_id, p).is_err()
        {
            self.f.refused_at_start += 1;
        } else {
            // Accepted because the first goal had already ended.
            self.accepted(self.next_goal_id);
        }
        self.next_goal_id += 1;
    }

    /// The command's tick `t`: the loop (supervision, then the machine), the
    /// invariants on its commands, then the backend. Returns whether the command is over.
    fn tick_once(&mut self, soak: &mut Soak, command: &mut Command, t: u64) -> bool {
        if Some(t) == command.stop_at {
            self.machine.request_stop();
        }
        if Some(t) == command.second_goal_at {
            self.second_goal(soak, &command.targets);
        }
        let active = command.active_fault(t, &mut self.f);
        let silent = active.is_some_and(|x| x.kind == FaultKind::BackendSilence);
        let (ends, alive) = self.supervise(active, silent);

        let out = self.machine.tick(&self.view);
        self.f.guard_trips += out.guard_tripped as u64;
        let s = *self.machine.setpoint();
        let magnets = self.machine.magnet_on();
        self.check_commands(&soak.model, &s, magnets, alive);
        self.count_outcomes(ends.into_iter().chain([out.finished]).flatten());
        self.backend_tick(soak, active, t, silent, &s, magnets);
        command.over(t, &self.machine)
    }

    /// The newest feedback through supervision (none while the backend is
    /// silent), then supervision's tick, each decision carried out on the
    /// machine. Returns the goal ends the holds produced and whether the
    /// backend is alive.
    fn supervise(
        &mut self,
        active: Option<ScheduledFault>,
        silent: bool,
    ) -> ([Option<GoalEnd>; 2], bool) {
        let mut ends: [Option<GoalEnd>; 2] = [None, None];
        let mut held = false;
        if !silent {
            if let Some(x) = active.filter(|x| x.kind == FaultKind::MagnetDrop) {
                self.feedback.latched[x.end] = 0;
                self.feedback.latched_base[x.end] = -1;
            }
            self.view = FeedbackView::of(&self.feedback);
            let action = self.supervisor.on_feedback(
                &self.feedback,
                self.now_ns,
                self.machine.stance(),
                &self.machine.setpoint().q,
                GoalActivity::of(self.machine.is_busy()),
            );
            let (end, h) = act(action, &mut self.machine);
            ends[0] = end;
            held |= h;
        }
        let (end, h) = act(self.supervisor.on_tick(self.now_ns), &mut self.machine);
        ends[1] = end;
        held |= h;
        if held {
            self.f.resync_holds += 1;
            self.previous_q = self.machine.setpoint().q;
            self.previous_phase = self.machine.phase_code();
        }
        let alive = self.supervisor.alive();
        if alive {
            self.lost_since = None;
        } else if self.lost_since.is_none() {
            self.lost_since = Some(self.tick);
        }
        (ends, alive)
    }

    /// A breach of `v` at this tick, with `detail`; the first few are kept to replay.
    fn breach_with(&mut self, v: Violation, detail: &str) {
        *self.f.violations.entry(v).or_default() += 1;
        if self.f.first_violations.len() < 10 {
            self.f.first_violations.push(format!(
                "seed {} tick {}: {v:?} {detail}",
                self.seed, self.tick
            ));
        }
    }

    fn breach(&mut self, v: Violation) {
        self.breach_with(v, "");
    }

    /// Invariants on the daemon's commands this tick: the magnets, every
    /// joint's setpoint, motion without feedback, the phase change.
    fn check_commands(
        &mut self,
        model: &ArmModel,
        s: &JointState,
        magnets: [bool; 2],
        alive: bool,
    ) {
        for (end, &on) in magnets.iter().enumerate() {
            if self.view.latched[end] && !on && !self.view.latched[1 - end] {
                self.breach(Violation::UnlatchWithoutOtherLatched);
            }
        }
        for j in 0..JOINTS {
            let limit = model.limits[j].max_velocity * DT * (1.0 + 1e-6) + 1e-12;
            if !(s.q[j].is_finite() && s.qd[j].is_finite() && s.qdd[j].is_finite()) {
                self.breach(Violation::NonFiniteSetpoint);
            } else if (s.q[j] - self.previous_q[j]).abs() > limit {
                self.breach(Violation::SetpointJump);
            }
        }
        let moved = (s.q - self.previous_q).amax() > 0.0;
        if let Some(since) = self.lost_since.filter(|_| moved) {
            self.f.ticks_moving_without_feedback += 1;
            if self.tick - since > BLIND_DECELERATION_TICKS {
                self.breach(Violation::MotionWithoutFeedback);
            }
        }
        self.previous_q = s.q;
        let previous = self.previous_phase;
        let phase = self.machine.phase_code();
        let change = || format!("{previous:?} -> {phase:?}");
        if !alive && starts_motion(previous, phase) {
            self.breach_with(Violation::MotionStartedWithoutFeedback, &change());
        }
        if phase != previous {
            *self
                .f
                .transitions
                .entry((previous as u8, phase as u8))
                .or_default() += 1;
            if !transition_allowed(previous, phase) {
                self.breach_with(Violation::TransitionOutsideModel, &change());
            }
            self.previous_phase = phase;
        }
    }

    /// Every goal end of this tick: one outcome per goal, a second is a breach.
    fn count_outcomes(&mut self, ends: impl Iterator<Item = GoalEnd>) {
        for end in ends {
            let n = self.outcomes_of.entry(end.goal_id).or_default();
            *n += 1;
            if *n > 1 {
                self.breach(Violation::SecondOutcome);
            } else {
                *self
                    .f
                    .outcomes
                    .entry(outcome_label(end.outcome, end.abort.cause))
                    .or_default() += 1;
            }
        }
    }

    /// The backend this tick: a new incarnation, a refused or applied
    /// setpoint, a read (none while silent), then the invariants on the arm.
    fn backend_tick(
        &mut self,
        soak: &Soak,
        active: Option<ScheduledFault>,
        t: u64,
        silent: bool,
        s: &JointState,
        magnets: [bool; 2],
    ) {
        self.now_ns += (DT * 1e9) as u64;
        if active.is_some_and(|x| x.kind == FaultKind::NewIncarnation && t == x.at) {
            self.backend = soak.backend(&self.sim_world, self.now_ns);
            self.incarnation += 1;
        }
        if !silent {
            let mut sp = Setpoint::new(
                self.tick,
                self.now_ns,
                s.q.into(),
                s.qd.into(),
                s.qdd.into(),
                magnets,
            );
            if active.is_some_and(|x| x.kind == FaultKind::RefusedSetpoints) {
                sp.version = sp.version.wrapping_add(1);
            }
            let verdict = self
                .backend
                .apply(&sp, self.now_ns)
                .expect("the backend takes a write");
            self.measured = self.backend.read();
            self.feedback = answer(
                &self.measured,
                self.fingerprints,
                self.tick,
                verdict,
                self.incarnation,
                self.now_ns,
            );
        } else {
            // A silent backend is a hung one: it neither moves nor answers.
        }
        if !(self.measured.ends[0].is_latched() || self.measured.ends[1].is_latched())
            || self.backend.backend().free_floating()
        {
            self.breach(Violation::BothEndsFree);
        }
        let gap = (self.measured.q - s.q).amax();
        self.f.max_tracking_gap = self.f.max_tracking_gap.max(gap);
    }

    /// The figures, with every accepted goal that never ended counted.
    fn finish(mut self) -> SoakFigures {
        for (&id, &n) in &self.outcomes_of {
            if n == 0 {
                *self
                    .f
                    .violations
                    .entry(Violation::GoalWithoutOutcome)
                    .or_default() += 1;
                if self.f.first_violations.len() < 10 {
                    self.f
                        .first_violations
                        .push(format!("seed {}: goal {id} has no outcome", self.seed));
                }
            }
        }
        self.f.ticks = self.tick;
        self.f
    }
}

/// The backend's answer to the last setpoint, as armsim sends it.
fn answer(
    m: &MeasuredState,
    fingerprints: SetupFingerprints,
    seq: u64,
    verdict: SetpointVerdict,
    incarnation: u64,
    now: u64,
) -> Feedback {
    let identity = BackendIdentity {
        incarnation,
        setup_fingerprint: fingerprints.setup,
        arm_fingerprint: fingerprints.arm,
        world_fingerprint: fingerprints.world,
    };
    feedback_from(m, identity, seq, now, now, verdict)
}
