//! One arm on one station in-process against the kinematic backend, walked
//! goal after goal, with every tick checked against the joint limits (and,
//! when asked, the station's solids) independently of the planner.
use super::tick_clearance::TickClearance;
use inchworm_backend::{ActiveDriver, MeasuredState, SimulatorQueries};
use inchworm_daemon::r#loop::step_machine::{FeedbackView, GoalEnd, StepMachine};
use inchworm_hosting::active_driver;
use inchworm_kinematics::{ArmEnd, ArmModel, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{PlanError, Planner};
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::{PhaseCode, Setpoint};
use inchworm_sim::{KinematicArm, KinematicBackend};

pub const DT: f64 = 1e-3;

/// What the step machine reads of a backend's measured state.
pub fn view(m: &MeasuredState) -> FeedbackView {
    FeedbackView {
        latched: [
            m.ends[0].latched_base.is_some(),
            m.ends[1].latched_base.is_some(),
        ],
        latch_failed: [m.ends[0].latch_failed, m.ends[1].latch_failed],
        magnet_on: [m.ends[0].magnet_on, m.ends[1].magnet_on],
        coil_current_ma: [
            m.ends[0].coil_current_ma.into(),
            m.ends[1].coil_current_ma.into(),
        ],
        q: m.q,
        effort: m.effort,
    }
}

/// A joint vector as the wire's array.
pub fn array(v: &JointVector) -> [f64; 7] {
    [v[0], v[1], v[2], v[3], v[4], v[5], v[6]]
}

/// The time of tick `tick` on the tests' clock (ns).
pub fn tick_ns(tick: u64) -> u64 {
    (tick as f64 * DT * 1e9) as u64
}

/// The machine's setpoint as the wire carries it at `tick`, sent at `now_ns`.
pub fn setpoint_of(machine: &StepMachine, tick: u64, now_ns: u64) -> Setpoint {
    let s = machine.setpoint();
    Setpoint::new(
        tick,
        now_ns,
        array(&s.q),
        array(&s.qd),
        array(&s.qdd),
        machine.magnet_on(),
    )
}

/// The machine's setpoint applied by the backend at `now_ns`; what it then measures.
pub fn apply_setpoint(
    backend: &mut ActiveDriver<KinematicArm>,
    machine: &StepMachine,
    tick: u64,
    now_ns: u64,
) -> MeasuredState {
    backend
        .apply(&setpoint_of(machine, tick, now_ns), now_ns)
        .unwrap();
    backend.read()
}

/// One arm on one station, walked goal after goal.
pub struct Walker {
    pub model: ArmModel,
    pub world: World,
    pub tuning: StepTuning,
    pub backend: ActiveDriver<KinematicArm>,
    pub machine: StepMachine,
    pub measured: MeasuredState,
    pub tick: u64,
    /// The setpoints of the last two ticks, for the acceleration check.
    pub history: [JointVector; 2],
    /// Tick at which the running goal is asked to stop.
    pub stop_at: Option<u64>,
    /// When set, every tick's clearance is measured by this check of its
    /// own and must keep half the planner's margin.
    pub clearance: Option<TickClearance>,
    /// The least clearance it measured, and between what.
    pub least_clearance: (f64, String),
}

impl Walker {
    pub fn new(arm: &str, world: &str) -> Walker {
        Walker::on(
            ArmModel::preset(arm).unwrap(),
            World::preset(world).unwrap(),
        )
    }

    pub fn on(model: ArmModel, world: World) -> Walker {
        let tuning = StepTuning::default();
        let stance = Stance::initial(&world);
        let q0 = JointVector::from_column_slice(&world.home);
        let backend = active_driver(KinematicBackend::new(), &model, &world, 0)
            .expect("configure and activate");
        let measured = backend.read();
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
            least_clearance: (f64::INFINITY, String::new()),
        }
    }

    pub fn base(&self, name: &str) -> usize {
        self.world.base_index(name).unwrap()
    }

    /// Plans a walk from where the arm stands and, if accepted, runs it to its end.
    pub fn walk(&mut self, targets: &[usize]) -> Result<GoalEnd, PlanError> {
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
            let now = tick_ns(self.tick);
            self.measured = apply_setpoint(&mut self.backend, &self.machine, self.tick, now);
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
            self.check_clearance();
            ends.extend(out.finished);
            if !self.machine.is_busy() && self.machine.phase_code() == PhaseCode::Idle {
                break;
            }
        }
        assert_eq!(ends.len(), 1, "exactly one outcome: {ends:?}");
        Ok(ends[0])
    }

    pub fn planner(&self) -> Planner<'_> {
        Planner {
            model: &self.model,
            world: &self.world,
            tuning: &self.tuning,
            dt: DT,
        }
    }

    /// Whether the end that swings next can leave its base.
    pub fn can_back_away(&self) -> bool {
        self.planner()
            .plan_retreat(self.machine.stance(), &self.machine.setpoint().q)
            .is_ok()
    }

    /// The measured arm's clearance this tick, by the check of its own.
    fn check_clearance(&mut self) {
        let Some(check) = &self.clearance else { return };
        let end0 = self.backend.backend().end_pose_in_world(ArmEnd::End0);
        let (d, what) = check.least(&end0, &self.measured.q);
        let bound = 0.5 * self.tuning.clearance_margin;
        assert!(
            d >= bound - 1e-9,
            "tick {}: {what} {d:.4} m apart, under {bound} m ({:?})",
            self.tick,
            self.machine.phase_code()
        );
        if d < self.least_clearance.0 {
            self.least_clearance = (d, what);
        }
    }

    /// Checks every tick from now on against the station's solids.
    pub fn check_clearance_every_tick(&mut self) {
        self.clearance = Some(TickClearance::new(
            &self.model,
            &self.world,
            self.tuning.face_standoff,
        ));
    }

    /// Velocity and acceleration of the commanded joints by finite differences,
    /// and the joint range, on every tick.
    pub fn check_setpoint(&mut self) {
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
