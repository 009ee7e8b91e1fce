//! The stub's emergency stop: from the daemon's brake command or from the estop input
//! of its process image, in order quick stop, brake outputs, drives disabled; latched
//! until a reset (the setpoints' reset count) with the input let go, then a brake
//! release enables the drives where the arm is and lifts the brakes.
use inchworm_backend::{ActiveDriver, BackendSetup, Driver};
use inchworm_hw::{EstopStage, HwArm, HwBackend, Injection, SimulatedBus};
use inchworm_kinematics::{ArmModel, JointVector, World, JOINTS};
use inchworm_protocol::{DriveState, Setpoint};
use std::time::Duration;

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;

struct Stub {
    driver: ActiveDriver<HwArm<SimulatedBus>>,
    home: JointVector,
    t: u64,
    seq: u64,
    reset_seq: u16,
}

impl Stub {
    fn new(injections: Vec<Injection>) -> Stub {
        let setup = BackendSetup::at_world_start(
            ArmModel::preset("default").unwrap(),
            World::preset("default").unwrap(),
        );
        let home = setup.initial.q;
        let driver = Driver::new(HwBackend::simulated(injections))
            .start(setup, T0)
            .expect("configure and activate");
        Stub {
            driver,
            home,
            t: T0,
            seq: 0,
            reset_seq: 0,
        }
    }

    /// One setpoint a millisecond for `ms` ms at `q`, brakes as given.
    fn send(&mut self, q: &JointVector, brakes: bool, ms: u64) {
        for _ in 0..ms {
            self.seq += 1;
            let mut s = Setpoint::new(
                self.seq,
                self.seq,
                (*q).into(),
                [0.0; JOINTS],
                [0.0; JOINTS],
                [true, false],
            );
            s.daemon_incarnation = 0xE5;
            s.brakes = brakes as u8;
            s.reset_seq = self.reset_seq;
            self.driver.apply(&s, self.t).unwrap();
            self.t += MS;
        }
    }

    fn stage(&self) -> Option<EstopStage> {
        self.driver.backend().driver().estop_stage()
    }

    fn states(&self) -> Vec<DriveState> {
        self.driver
            .drives()
            .unwrap()
            .iter()
            .map(|d| d.state)
            .collect()
    }
}

#[test]
fn the_brake_command_quick_stops_then_brakes_then_disables_and_a_reset_lifts_it() {
    let mut stub = Stub::new(Vec::new());
    let home = stub.home;
    stub.send(&home, false, 5);
    // The command, then one bus cycle on it.
    stub.send(&home, true, 2);
    assert_eq!(stub.stage(), Some(EstopStage::QuickStop));
    assert!(stub
        .states()
        .iter()
        .all(|s| *s == DriveState::QuickStopActive));
    assert!(!stub.driver.read().brakes_engaged);
    stub.send(&home, true, 11);
    assert_eq!(stub.stage(), Some(EstopStage::Braking));
    assert!(stub.driver.read().brakes_engaged);
    stub.send(&home, true, 25);
    assert_eq!(stub.stage(), Some(EstopStage::Disabled));
    assert!(
        stub.states()
            .iter()
            .all(|s| *s == DriveState::SwitchOnDisabled),
        "{:?}",
        stub.states()
    );
    // Setpoints that move are not followed while stopped.
    let mut away = home;
    away[0] += 0.3;
    stub.send(&away, true, 50);
    let state = stub.driver.read();
    assert!(
        (state.q - home).amax() < 1e-6,
        "the arm stands: {:?}",
        state.q
    );
    // Brakes off without a reset: still stopped.
    stub.send(&home, false, 20);
    assert_eq!(stub.stage(), Some(EstopStage::Disabled));
    // A reset (the count changes) with the brakes off: enabled where the arm is.
    stub.reset_seq += 1;
    stub.send(&home, false, 1);
    assert_eq!(stub.stage(), None);
    assert!(stub
        .states()
        .iter()
        .all(|s| *s == DriveState::OperationEnabled));
    assert!(!stub.driver.read().brakes_engaged);
    stub.send(&away, false, 400);
    let moved = stub.driver.read().q[0] - home[0];
    assert!(
        moved > 0.25,
        "the arm follows again: joint 1 moved {moved} rad"
    );
}

#[test]
fn the_estop_input_stops_the_stub_by_itself_and_holds_it_while_pressed() {
    let mut stub = Stub::new(vec![Injection::EmergencyStop {
        at: Duration::from_millis(20),
        held: Some(Duration::from_millis(200)),
    }]);
    let home = stub.home;
    stub.send(&home, false, 100);
    let state = stub.driver.read();
    assert!(state.estop_input, "the input reads pressed");
    assert!(state.brakes_engaged);
    assert_eq!(stub.stage(), Some(EstopStage::Disabled));
    assert!(state.ends[0].is_latched(), "the support's coil stays on");
    // A reset while the input is pressed lifts nothing.
    stub.reset_seq += 1;
    stub.send(&home, false, 20);
    assert_eq!(stub.stage(), Some(EstopStage::Disabled));
    // Let go (after 220 ms of bus time): the input reads released, the stop stands
    // until a reset.
    stub.send(&home, true, 150);
    assert!(!stub.driver.read().estop_input);
    assert_eq!(stub.stage(), Some(EstopStage::Disabled));
    stub.reset_seq += 1;
    stub.send(&home, false, 2);
    assert_eq!(stub.stage(), None);
    assert!(stub
        .states()
        .iter()
        .all(|s| *s == DriveState::OperationEnabled));
}
