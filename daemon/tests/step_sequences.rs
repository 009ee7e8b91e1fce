//! Sequences of steps on one arm that keeps walking, in-process against the
//! kinematic backend: after any accepted step the arm can take another one.
//! Every tick is checked against the joint limits independently of the planner.
use inchworm_backend::{BackendSetup, Driver, MeasuredState, SimulatorQueries};
use inchworm_daemon::stance::Stance;
use inchworm_daemon::step_machine::{FeedbackView, GoalEnd, StepMachine};
use inchworm_daemon::step_plan::{PlanError, Planner};
use inchworm_daemon::tuning::StepTuning;
use inchworm_kinematics::{
    ArmEnd, ArmModel, Chain, CollisionModel, IkError, JointVector, Pose, World,
};
use inchworm_protocol::{OutcomeCode, PhaseCode, Setpoint};
use inchworm_sim::KinematicBackend;
use proptest::prelude::*;

const DT: f64 = 1e-3;

fn view(m: &MeasuredState) -> FeedbackView {
    FeedbackView {
        latched: [
            m.ends[0].latched_base.is_some(),
            m.ends[1].latched_base.is_some(),
        ],
        latch_failed: [m.ends[0].latch_failed, m.ends[1].latch_failed],
        q: m.q,
    }
}

fn array(v: &JointVector) -> [f64; 7] {
    [v[0], v[1], v[2], v[3], v[4], v[5], v[6]]
}

/// One arm on one station, walked goal after goal.
struct Walker {
    model: ArmModel,
    world: World,
    tuning: StepTuning,
    backend: Driver<KinematicBackend>,
    machine: StepMachine,
    measured: MeasuredState,
    tick: u64,
    /// The setpoints of the last two ticks, for the acceleration check.
    history: [JointVector; 2],
    /// Tick at which the running goal is asked to stop.
    stop_at: Option<u64>,
    /// When set, every tick's clearance is checked against this model.
    clearance: Option<CollisionModel>,
}

impl Walker {
    fn new(arm: &str, world: &str) -> Walker {
        Walker::on(
            ArmModel::preset(arm).unwrap(),
            World::preset(world).unwrap(),
        )
    }

    fn on(model: ArmModel, world: World) -> Walker {
        let tuning = StepTuning::default();
        let stance = Stance::initial(&world);
        let q0 = JointVector::from_column_slice(&world.home);
        let mut backend = Driver::new(KinematicBackend::new());
        backend
            .configure(BackendSetup::at_world_start(model.clone(), world.clone()))
            .unwrap();
        backend.activate(0).unwrap();
        let measured = backend.read().unwrap();
        let machine = StepMachine::new(&model, &world, tuning, DT, stance, q0);
        Walker {
            model,
            world,
            tuning,
            backend,
            machine,
            measured,
            tick: 0,
            history: [q0, q0],
            stop_at: None,
            clearance: None,
        }
    }

    fn base(&self, name: &str) -> usize {
        self.world.base_index(name).unwrap()
    }

    /// Plans a walk from where the arm stands and, if accepted, runs it to its end.
    fn walk(&mut self, targets: &[usize]) -> Result<GoalEnd, PlanError> {
        let plan =
            self.planner()
                .plan_walk(self.machine.stance(), self.machine.setpoint().q, targets)?;
        let goal_id = self.tick + 1;
        self.machine
            .start(goal_id, plan)
            .expect("the machine starts where the plan starts");
        let mut ends = Vec::new();
        let deadline = self.tick + 300_000;
        while self.tick < deadline {
            self.tick += 1;
            if Some(self.tick) == self.stop_at {
                self.machine.request_stop();
            }
            let out = self.machine.tick(&view(&self.measured));
            assert!(!out.guard_tripped, "tick {}: last hold released", self.tick);
            self.check_setpoint();
            let s = *self.machine.setpoint();
            let now = (self.tick as f64 * DT * 1e9) as u64;
            let sp = Setpoint::new(
                self.tick,
                now,
                array(&s.q),
                array(&s.qd),
                array(&s.qdd),
                self.machine.magnet_on(),
            );
            self.backend.apply(&sp, now).unwrap();
            self.measured = self.backend.read().unwrap();
            let latched = view(&self.measured).latched;
            assert!(
                latched[0] || latched[1],
                "tick {}: both ends free",
                self.tick
            );
            assert!(
                !self.backend.backend().free_floating(),
                "tick {}: floating",
                self.tick
            );
            ends.extend(out.finished);
            if !self.machine.is_busy() && self.machine.phase_code() == PhaseCode::Idle {
                break;
            }
        }
        assert_eq!(ends.len(), 1, "exactly one outcome: {ends:?}");
        Ok(ends[0])
    }

    fn planner(&self) -> Planner<'_> {
        Planner {
            model: &self.model,
            world: &self.world,
            tuning: &self.tuning,
            dt: DT,
        }
    }

    /// Whether the end that swings next can leave its base.
    fn can_back_away(&self) -> bool {
        self.planner()
            .plan_retreat(self.machine.stance(), &self.machine.setpoint().q)
            .is_ok()
    }

    /// Velocity and acceleration of the commanded joints by finite differences,
    /// and the joint range, on every tick.
    fn check_setpoint(&mut self) {
        let q = self.machine.setpoint().q;
        let [q2, q1] = self.history;
        for (j, l) in self.model.limits.iter().enumerate() {
            let v = (q[j] - q1[j]) / DT;
            let a = (q[j] - 2.0 * q1[j] + q2[j]) / (DT * DT);
            assert!(
                v.abs() <= l.max_velocity * (1.0 + 1e-6),
                "tick {}: joint {} at {v} rad/s",
                self.tick,
                j + 1
            );
            assert!(
                a.abs() <= l.max_acceleration * 1.05,
                "tick {}: joint {} at {a} rad/s^2 ({:?})",
                self.tick,
                j + 1,
                self.machine.phase_code()
            );
            assert!(
                q[j] >= l.min && q[j] <= l.max,
                "joint {} out of range",
                j + 1
            );
        }
        self.history = [q1, q];
    }
}

fn succeeded(end: Result<GoalEnd, PlanError>, what: &str) {
    match end {
        Ok(e) => assert_eq!(e.outcome, OutcomeCode::Succeeded, "{what}: {:?}", e.reason),
        Err(e) => panic!("{what}: rejected: {e}"),
    }
}

#[test]
fn after_the_demo_walk_the_arm_steps_back_to_the_floor_and_on() {
    let mut w = Walker::new("default", "default");
    let (floor, wall, ceiling) = (w.base("floor"), w.base("wall"), w.base("ceiling"));
    succeeded(w.walk(&[wall, ceiling]), "the demo walk");
    assert!(w.can_back_away(), "stranded after the demo walk");
    succeeded(w.walk(&[floor]), "back to the floor");
    succeeded(w.walk(&[wall]), "then the wall");
    succeeded(w.walk(&[ceiling]), "then the ceiling");
    succeeded(w.walk(&[floor, wall]), "and a walk of two");
}

/// The seed arm (0.5 m links) cannot fold small enough to reach the ceiling
/// from the wall, 0.39 m away: that step is refused before motion with the
/// geometric reason, and the arm goes on walking from where it stands.
/// The seed arm (0.5 m links) cannot fold small enough to reach the ceiling
/// from the wall, 0.39 m away: after its first step that step is refused
/// before motion with the geometric reason, and the arm is not stranded.
#[test]
fn the_seed_arm_steps_and_is_refused_only_what_it_cannot_reach() {
    let mut w = Walker::new("seed", "default");
    let (wall, ceiling) = (w.base("wall"), w.base("ceiling"));
    succeeded(w.walk(&[wall]), "first step");
    assert!(w.can_back_away(), "the seed arm is stranded on the wall");
    match w.walk(&[ceiling]) {
        Err(PlanError::OutOfReach { reason, .. }) => assert!(
            matches!(reason, IkError::WristNearAxis { distance, min_distance } if distance < min_distance),
            "{reason}"
        ),
        other => panic!("the ceiling is closer to the wall than the seed arm folds: {other:?}"),
    }
}

/// One command of a random sequence: a walk to these bases (by index), stopped
/// after this many ticks if given.
#[derive(Debug, Clone)]
struct Command {
    targets: Vec<usize>,
    stop_after: Option<u64>,
}

fn command() -> impl Strategy<Value = Command> {
    (
        prop::collection::vec(0usize..3, 1..=2),
        prop::option::weighted(0.3, 1u64..6000),
    )
        .prop_map(|(targets, stop_after)| Command {
            targets,
            stop_after,
        })
}

impl Walker {
    /// Runs `command`; returns the goal's end, or the planner's refusal.
    fn run(&mut self, command: &Command) -> Result<GoalEnd, PlanError> {
        self.stop_at = command.stop_after.map(|n| self.tick + n);
        let end = self.walk(&command.targets);
        self.stop_at = None;
        end
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5, ..ProptestConfig::default() })]

    /// Random walks on the default station, some stopped part way, some to
    /// bases the arm already holds: every refusal names its reason, every
    /// accepted goal ends once with the per-tick limits kept (checked in
    /// `walk`), and after every goal that succeeded the next legal step is
    /// accepted and the end that swings next can back away from its base.
    #[test]
    fn no_accepted_step_strands_the_arm(commands in prop::collection::vec(command(), 3..6)) {
        let mut w = Walker::new("default", "default");
        let mut last_succeeded = true;
        for command in &commands {
            let stance = w.machine.stance();
            let legal = legal_walk(&command.targets, stance.support_base, stance.swing_base);
            match w.run(command) {
                Ok(end) => {
                    prop_assert!(legal, "an illegal walk was accepted: {:?}", command);
                    last_succeeded = end.outcome == OutcomeCode::Succeeded;
                    if last_succeeded {
                        prop_assert!(w.can_back_away(), "stranded after {:?}", command);
                    } else {
                        prop_assert!(
                            command.stop_after.is_some() && end.reason.as_str().contains("stopped"),
                            "{:?} ended {:?}", command, end
                        );
                    }
                }
                Err(refusal) => {
                    prop_assert!(!refusal.to_string().is_empty());
                    prop_assert!(
                        !(legal && last_succeeded),
                        "a legal walk from a planned stance was refused: {:?}: {}", command, refusal
                    );
                }
            }
        }
    }
}

/// Whether every step of `targets` goes to a base neither end holds at that
/// point of the walk.
fn legal_walk(targets: &[usize], mut support: usize, mut swing: Option<usize>) -> bool {
    for &t in targets {
        if t == support || swing == Some(t) {
            return false;
        }
        (support, swing) = (t, Some(support));
    }
    true
}

/// A post put where the first step's direct transfer sweeps link 4: the step
/// is then planned around it (through raised postures) and walked with every
/// tick clear of it, or refused naming the link and the post.
#[test]
fn a_solid_in_the_transfers_way_is_gone_around_or_named() {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let free = Walker::on(model.clone(), world.clone());
    let wall = free.base("wall");
    let plan = free
        .planner()
        .plan_walk(free.machine.stance(), free.machine.setpoint().q, &[wall])
        .unwrap();
    let step = *plan.step(0).unwrap();
    assert_eq!(
        step.transfer.segments().len(),
        1,
        "the free station needs no detour"
    );
    let middle = step.transfer.eval(0.5 * step.transfer.duration()).q;
    let mut frames = [Pose::identity(); 8];
    Chain::new(&model, ArmEnd::End0).fk_frames(&middle, &mut frames);
    let root = Stance::initial(&world).root_in_world(&world);
    let p = (root * frames[4]).translation.vector;
    let text = format!(
        "{}\n[[solid]]\nname = \"post\"\ncenter = [{}, {}, {}]\nhalf_extents = [0.03, 0.03, 0.03]\n",
        include_str!("../../config/worlds/default.toml"),
        p.x,
        p.y,
        p.z
    );
    let blocked = World::from_toml_str(&text, "post.toml").unwrap();
    let mut w = Walker::on(model.clone(), blocked.clone());
    w.clearance = Some(CollisionModel::new(
        &model,
        &blocked,
        w.tuning.face_standoff,
    ));
    match w.walk(&[wall]) {
        Ok(end) => {
            assert_eq!(end.outcome, OutcomeCode::Succeeded, "{:?}", end.reason);
            println!("walked around the post");
        }
        Err(e) => {
            let text = e.to_string();
            println!("refused: {text}");
            assert!(text.contains("link ") && text.contains("`post`"), "{text}");
        }
    }
}
