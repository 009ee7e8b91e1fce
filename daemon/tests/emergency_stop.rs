//! The emergency stop in every phase of the default walk, tick by tick against the
//! kinematic backend (no processes, no clocks, so every phase is hit exactly): the
//! goal ends `aborted: emergency stop ...`; every joint decelerates within its full
//! acceleration limit, never faster than its velocity limit, and comes to rest; a
//! magnet is on exactly where the backend reports a latch (a holding magnet is never
//! switched off, a free end's is); the brakes engage at rest and the backend holds
//! there; a release then a reset clear it; and the next step plans from where the
//! arm stands and is walked to its end.
use inchworm_backend::{ActiveDriver, SimulatorQueries};
use inchworm_daemon::r#loop::abort::Abort;
use inchworm_daemon::r#loop::emergency_stop::{EmergencyStop, EstopRefusal, EstopReset};
use inchworm_daemon::r#loop::step_machine::StepMachine;
use inchworm_hosting::active_driver;
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::Planner;
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::{EmergencyStopSource, EmergencyStopState, OutcomeCode, PhaseCode};
use inchworm_sim::{KinematicArm, KinematicBackend};

mod common;
use common::walker::{setpoint_of, tick_ns, view, DT};

struct Arm {
    model: ArmModel,
    world: World,
    backend: ActiveDriver<KinematicArm>,
    machine: StepMachine,
    estop: EmergencyStop,
    tick: u64,
    /// The last two setpoints' positions.
    history: [JointVector; 2],
    /// Largest finite-difference acceleration over each joint's limit while stopping.
    worst_acceleration_share: f64,
}

impl Arm {
    fn new() -> Arm {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let q0 = JointVector::from_column_slice(&world.home);
        let backend = active_driver(KinematicBackend::new(), &model, &world, 0)
            .expect("configure and activate");
        let machine = StepMachine::new(
            &model,
            &world,
            StepTuning::default(),
            DT,
            Stance::initial(&world),
            q0,
        );
        Arm {
            model,
            world,
            backend,
            machine,
            estop: EmergencyStop::default(),
            tick: 0,
            history: [q0, q0],
            worst_acceleration_share: 0.0,
        }
    }

    fn planner(&self) -> Planner<'_> {
        // The tuning is the machine's own default.
        static TUNING: std::sync::OnceLock<StepTuning> = std::sync::OnceLock::new();
        Planner {
            model: &self.model,
            world: &self.world,
            tuning: TUNING.get_or_init(StepTuning::default),
            dt: DT,
        }
    }

    fn start(&mut self, id: u64, targets: &[usize]) {
        let plan = self
            .planner()
            .plan_walk(self.machine.stance(), self.machine.setpoint().q, targets)
            .expect("the walk plans from where the arm stands");
        self.machine.start(id, plan).expect("the goal starts");
    }

    /// One tick as the loop runs it; the goal's end if it ended.
    fn tick(&mut self) -> Option<inchworm_daemon::r#loop::step_machine::GoalEnd> {
        self.tick += 1;
        let measured = self.backend.read();
        let fb = view(&measured);
        let out = self.machine.tick(&fb);
        self.estop.after_tick(&mut self.machine, fb.latched, &fb.q);
        let s = *self.machine.setpoint();
        let stopping = self.estop.state() == EmergencyStopState::Stopping;
        for j in 0..7 {
            let limits = self.model.limits[j];
            let step = (s.q[j] - self.history[1][j]).abs();
            assert!(
                step <= limits.max_velocity * DT * (1.0 + 1e-6) + 1e-12,
                "tick {}: joint {} stepped {step} rad",
                self.tick,
                j + 1
            );
            if stopping {
                let accel = (s.q[j] - 2.0 * self.history[1][j] + self.history[0][j]) / (DT * DT);
                self.worst_acceleration_share = self
                    .worst_acceleration_share
                    .max(accel.abs() / limits.max_acceleration);
            }
        }
        self.history = [self.history[1], s.q];
        let now = tick_ns(self.tick);
        let mut sp = setpoint_of(&self.machine, self.tick, now);
        sp.brakes = self.estop.brakes() as u8;
        self.backend.apply(&sp, now).unwrap();
        let after = view(&self.backend.read());
        assert!(
            after.latched[0] || after.latched[1],
            "tick {}: both ends unlatched",
            self.tick
        );
        assert!(!self.backend.backend().free_floating());
        if self.estop.engaged() {
            assert_eq!(
                self.machine.magnet_on(),
                fb.latched,
                "tick {}: during the stop a magnet is on exactly where a latch is",
                self.tick
            );
        }
        out.finished
    }
}

/// Walks the default walk, sets off the stop at the first tick in `phase`, and checks
/// everything up to a reset and a step from where the arm stopped.
fn stop_in(phase: PhaseCode) {
    let mut arm = Arm::new();
    arm.start(1, &[1, 2]);
    let mut hit = false;
    let mut ended = None;
    for _ in 0..60_000 {
        if arm.machine.phase_code() == phase && !hit {
            hit = true;
            arm.estop
                .engage(EmergencyStopSource::Command, &mut arm.machine);
        }
        if let Some(end) = arm.tick() {
            ended = Some(end);
        }
        if hit && arm.estop.state() == EmergencyStopState::Braked && ended.is_some() {
            break;
        }
    }
    assert!(hit, "the walk never reached {phase:?}");
    let end = ended.expect("the goal ended");
    assert_eq!(end.outcome, OutcomeCode::Aborted, "{phase:?}");
    assert!(
        end.abort
            .reason
            .as_str()
            .starts_with("emergency stop (armctl estop)"),
        "{phase:?}: {}",
        end.abort.reason
    );
    assert_eq!(arm.estop.state(), EmergencyStopState::Braked, "{phase:?}");
    assert!(
        arm.worst_acceleration_share <= 1.0 + 1e-3,
        "{phase:?}: the stop decelerated at {:.3} of a joint's acceleration limit",
        arm.worst_acceleration_share
    );
    let measured = arm.backend.read();
    assert!(
        measured.brakes_engaged,
        "{phase:?}: the backend's brakes are on"
    );
    assert!(measured.qd.iter().all(|v| *v == 0.0), "{phase:?}: at rest");

    // Braked: the arm holds; a reset before the release is refused.
    let held = measured.q;
    for _ in 0..200 {
        arm.tick();
    }
    assert_eq!(arm.backend.read().q, held, "{phase:?}: the brakes hold");
    assert_eq!(arm.estop.reset(), Err(EstopRefusal::NotReleased));
    arm.estop.release(false).unwrap();
    assert_eq!(arm.estop.reset(), Ok(EstopReset::Cleared));
    let measured = arm.backend.read();
    let stance = Stance {
        swing_base: measured.ends[arm.machine.stance().swing().index()].latched_base,
        ..arm.machine.stance()
    };
    arm.machine.hold_at(
        stance,
        measured.q,
        JointVector::zeros(),
        Abort::emergency_stop_reset(),
    );
    arm.tick();
    assert!(!arm.backend.read().brakes_engaged);

    // The next step plans from where the arm stands, onto a base neither end holds.
    let latched = arm.machine.stance().latched_bases();
    let target = (0..arm.world.bases.len())
        .find(|b| !latched.contains(&Some(*b)))
        .expect("a free base");
    arm.start(2, &[target]);
    let mut next = None;
    for _ in 0..60_000 {
        if let Some(end) = arm.tick() {
            next = Some(end);
            break;
        }
    }
    let next = next.expect("the step after the stop ends");
    assert_eq!(
        next.outcome,
        OutcomeCode::Succeeded,
        "{phase:?}: the step after the stop: {}",
        next.abort.reason
    );
}

#[test]
fn a_stop_in_transfer() {
    stop_in(PhaseCode::Transfer);
}

#[test]
fn a_stop_in_approach() {
    stop_in(PhaseCode::Approach);
}

#[test]
fn a_stop_in_latch() {
    stop_in(PhaseCode::Latch);
}

#[test]
fn a_stop_in_double_support() {
    stop_in(PhaseCode::DoubleSupport);
}

#[test]
fn a_stop_in_support_swap() {
    stop_in(PhaseCode::SupportSwap);
}

#[test]
fn a_stop_in_release() {
    stop_in(PhaseCode::Release);
}

#[test]
fn a_stop_in_retreat() {
    stop_in(PhaseCode::Retreat);
}

#[test]
fn a_stop_while_idle_brakes_and_a_second_press_keeps_it_braked() {
    let mut arm = Arm::new();
    arm.estop
        .engage(EmergencyStopSource::BackendInput, &mut arm.machine);
    for _ in 0..10 {
        arm.tick();
    }
    assert_eq!(arm.estop.state(), EmergencyStopState::Braked);
    assert_eq!(arm.machine.magnet_on(), [true, false]);
    assert_eq!(arm.estop.release(true), Err(EstopRefusal::InputPressed));
    arm.estop.release(false).unwrap();
    // Pressed again after the release: braked again, and the release is needed again.
    arm.estop
        .engage(EmergencyStopSource::BackendInput, &mut arm.machine);
    assert_eq!(arm.estop.state(), EmergencyStopState::Braked);
    assert_eq!(arm.estop.reset(), Err(EstopRefusal::NotReleased));
}
