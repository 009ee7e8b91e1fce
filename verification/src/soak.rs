//! A randomized soak over the real [`StepMachine`] and the real
//! [`KinematicBackend`], in-process and tick by tick on a simulated clock.
//!
//! One sequence: a fresh machine and backend at the world's start, then a few
//! random commands (a step to a random base, a walk, a stop at a random tick,
//! a goal sent while one runs) with random faults injected on the way (latch
//! failure, backend silence, a magnet drop reported by the backend, refused
//! setpoints, feedback from a new backend incarnation). The loop's own rule on
//! silence (see [`LoopRules`]) is applied as `control_loop.rs` applies it.
//! The invariants are checked on every tick; a breach is counted, never panics.
use crate::phase_table::transition_allowed;
use inchworm_daemon::stance::Stance;
use inchworm_daemon::step_machine::{FeedbackView, StepMachine};
use inchworm_daemon::step_plan::{Planner, WalkPlan};
use inchworm_daemon::tuning::StepTuning;
use inchworm_daemon::DaemonConfig;
use inchworm_kinematics::{ArmModel, JointVector, World, JOINTS};
use inchworm_protocol::{OutcomeCode, Setpoint};
use inchworm_sim::{Backend, BackendSetup, KinematicBackend, KinematicOptions, MeasuredState};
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
        self.max_tracking_gap = self.max_tracking_gap.max(other.max_tracking_gap);
        for (k, v) in other.transitions {
            *self.transitions.entry(k).or_default() += v;
        }
    }
}

/// The loop's reaction to feedback age, as `control_loop.rs` applies it
/// (`watch_feedback_age`): past the timeout a running goal is stopped, once per loss.
#[derive(Debug, Clone, Copy)]
pub struct LoopRules {
    pub feedback_timeout_ticks: u64,
}

impl LoopRules {
    pub fn of(config: &DaemonConfig) -> LoopRules {
        LoopRules {
            feedback_timeout_ticks: (config.feedback_timeout_s / DT).ceil() as u64,
        }
    }
}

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
    rules: LoopRules,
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

fn view_of(m: &MeasuredState) -> FeedbackView {
    FeedbackView {
        latched: [m.ends[0].is_latched(), m.ends[1].is_latched()],
        latch_failed: [m.ends[0].latch_failed, m.ends[1].latch_failed],
        q: m.q,
    }
}

/// The outcome's label: kind, and the reason's leading words (numbers cut).
fn outcome_label(outcome: OutcomeCode, reason: &str) -> String {
    let words: Vec<&str> = reason
        .split_whitespace()
        .take_while(|w| !w.chars().any(|c| c.is_ascii_digit()))
        .take(5)
        .collect();
    if words.is_empty() {
        outcome.name().to_string()
    } else {
        format!("{}: {}", outcome.name(), words.join(" "))
    }
}

impl Soak {
    pub fn new(model: ArmModel, world: World) -> Soak {
        let config = DaemonConfig::new("soak", model.clone(), world.clone());
        Soak {
            rules: LoopRules::of(&config),
            tuning: config.tuning,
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

    fn backend(&self, world: &World, now_ns: u64) -> KinematicBackend {
        let mut b = KinematicBackend::configured(
            BackendSetup::at_world_start(self.model.clone(), world.clone()),
            KinematicOptions::default(),
        )
        .expect("the kinematic backend configures");
        b.activate(now_ns).expect("the backend activates");
        b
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
        let mut measured = backend.read(now_ns).expect("read");
        let mut view = view_of(&measured);
        let mut tick = 0u64;
        let mut previous_q = machine.setpoint().q;
        let mut previous_phase = machine.phase_code();
        let mut outcomes_of: HashMap<u64, u32> = HashMap::new();
        let mut next_goal_id = 1u64;
        let mut silent_ticks = 0u64;
        let mut loss_reported = false;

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
            if machine.start(goal_id, plan).is_err() {
                f.refused_at_start += 1;
                continue;
            }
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
                        if machine.start(next_goal_id, p).is_err() {
                            f.refused_at_start += 1;
                        } else {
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

                // The loop's view: the newest feedback, or the last one while silent.
                if silent {
                    silent_ticks += 1;
                } else {
                    silent_ticks = 0;
                    loss_reported = false;
                    view = view_of(&measured);
                    if let Some(x) = active.filter(|x| x.kind == FaultKind::MagnetDrop) {
                        view.latched[x.end] = false;
                    }
                }
                if silent_ticks > self.rules.feedback_timeout_ticks && !loss_reported {
                    loss_reported = true;
                    if machine.is_busy() {
                        machine.request_stop();
                    }
                }

                let out = machine.tick(&view);
                f.guard_trips += out.guard_tripped as u64;
                let s = *machine.setpoint();
                let magnets = machine.magnet_on();

                // Invariants on the daemon's commands.
                let breach = |v: Violation, f: &mut SoakFigures| {
                    *f.violations.entry(v).or_default() += 1;
                    if f.first_violations.len() < 10 {
                        f.first_violations
                            .push(format!("seed {seed} tick {tick}: {v:?}"));
                    }
                };
                for end in 0..2 {
                    if view.latched[end] && !magnets[end] && !view.latched[1 - end] {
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
                previous_q = s.q;
                let phase = machine.phase_code();
                if phase != previous_phase {
                    *f.transitions
                        .entry((previous_phase as u8, phase as u8))
                        .or_default() += 1;
                    if !transition_allowed(previous_phase, phase) {
                        breach(Violation::TransitionOutsideModel, &mut f);
                    }
                    previous_phase = phase;
                }
                if let Some(end) = out.finished {
                    let n = outcomes_of.entry(end.goal_id).or_default();
                    *n += 1;
                    if *n > 1 {
                        breach(Violation::SecondOutcome, &mut f);
                    } else {
                        *f.outcomes
                            .entry(outcome_label(end.outcome, end.reason.as_str()))
                            .or_default() += 1;
                    }
                }

                // The backend: a new incarnation, a refused or applied setpoint, a read.
                now_ns += (DT * 1e9) as u64;
                if active.is_some_and(|x| x.kind == FaultKind::NewIncarnation && t == x.at) {
                    backend = self.backend(&sim_world, now_ns);
                }
                if !silent {
                    let mut sp =
                        Setpoint::new(tick, now_ns, s.q.into(), s.qd.into(), s.qdd.into(), magnets);
                    if active.is_some_and(|x| x.kind == FaultKind::RefusedSetpoints) {
                        sp.version = sp.version.wrapping_add(1);
                    }
                    backend
                        .write(&sp, now_ns)
                        .expect("the backend takes a write");
                    measured = backend.read(now_ns).expect("the backend reads");
                } else {
                    // A silent backend is a hung one: it neither moves nor answers.
                }
                if !(measured.ends[0].is_latched() || measured.ends[1].is_latched())
                    || measured.free_floating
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
