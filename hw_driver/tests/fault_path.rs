//! Faults of the stub reach the boundary as the non-fatal fault path: the
//! backend keeps running, the measured state carries the fault code and a
//! detail naming the drive, and a reset clears it.
use inchworm_backend::{ActiveDriver, BackendSetup, ConfiguredBackend, Driver};
use inchworm_hw::{HwArm, HwBackend, Injection};
use inchworm_kinematics::{ArmModel, JointVector, World, JOINTS};
use inchworm_protocol::{DriveState, FaultCode, Setpoint};
use std::time::Duration;

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;

fn setpoint(seq: u64, q: &JointVector) -> Setpoint {
    Setpoint::new(
        seq,
        seq,
        (*q).into(),
        [0.0; JOINTS],
        [0.0; JOINTS],
        [true, false],
    )
}

#[test]
fn a_drive_fault_is_reported_in_the_measured_state_and_reset_clears_it() {
    let (mut driver, home) = configured(vec![Injection::DriveFault {
        joint: 2,
        at: Duration::from_millis(50),
    }]);
    let mut t = T0;
    for seq in 1..=100 {
        driver.apply(&setpoint(seq, &home), t).expect("apply");
        t += MS;
    }
    let state = driver.read();
    let fault = state.fault.expect("the injected drive fault is reported");
    assert_eq!(fault.code, FaultCode::DriveFault);
    let detail = fault.detail.as_str();
    assert!(
        detail.contains("joint 3") && detail.contains("0xFF01"),
        "detail: {detail}"
    );
    assert_eq!(
        state.end(inchworm_kinematics::ArmEnd::End0).latched_base,
        Some(0),
        "the arm still hangs by its support"
    );

    let backend = driver.backend_mut();
    backend.driver_mut().reset(t).expect("reset");
    assert!(backend.read().fault.is_none(), "the reset clears the fault");
}

fn configured(injections: Vec<Injection>) -> (ActiveDriver<HwArm>, JointVector) {
    let driver = Driver::new(HwBackend::simulated(injections));
    let setup = BackendSetup::at_world_start(
        ArmModel::preset("default").expect("preset"),
        World::preset("default").expect("preset"),
    );
    let home = setup.initial.q;
    let driver = driver
        .configure(setup)
        .expect("configure")
        .activate(T0)
        .expect("activate");
    (driver, home)
}

fn drive_states(driver: &ActiveDriver<HwArm>) -> Vec<DriveState> {
    driver
        .drives()
        .expect("the stub has drives")
        .iter()
        .map(|d| d.state)
        .collect()
}

#[test]
fn the_reset_count_in_the_setpoints_resets_the_drives_once_and_only_on_a_change() {
    let (mut driver, home) = configured(vec![Injection::DriveFault {
        joint: 2,
        at: Duration::from_millis(50),
    }]);
    let daemon = 0xD1;
    let mut t = T0;
    let send = |driver: &mut ActiveDriver<HwArm>, seq: u64, reset_seq: u16, t: u64| {
        let mut s = setpoint(seq, &home);
        s.daemon_incarnation = daemon;
        s.reset_seq = reset_seq;
        driver.apply(&s, t).expect("apply");
    };
    for seq in 1..=100 {
        send(&mut driver, seq, 0, t);
        t += MS;
    }
    let states = drive_states(&driver);
    assert_eq!(states[2], DriveState::Fault, "{states:?}");
    let faulted = driver.drives().unwrap()[2];
    assert_eq!(faulted.error_code, 0xFF01);
    assert!(
        states
            .iter()
            .enumerate()
            .all(|(j, s)| j == 2 || *s == DriveState::QuickStopActive),
        "every other drive quick-stopped: {states:?}"
    );
    // The same count again is no request: the fault stands.
    for seq in 101..=110 {
        send(&mut driver, seq, 0, t);
        t += MS;
    }
    assert!(driver.read().fault.is_some());
    // One change of the count: fault reset (rising edge of bit 7) and enable.
    send(&mut driver, 111, 1, t);
    let state = driver.read();
    assert!(state.fault.is_none(), "{:?}", state.fault);
    assert!(
        drive_states(&driver)
            .iter()
            .all(|s| *s == DriveState::OperationEnabled),
        "{:?}",
        drive_states(&driver)
    );
    assert_eq!(driver.drives().unwrap()[2].error_code, 0, "0x603F cleared");
    assert!(
        driver
            .drives()
            .unwrap()
            .iter()
            .all(|d| d.following_error_rad.abs() < 1e-3),
        "enabled where the arm is"
    );
}

#[test]
fn a_reset_of_a_healthy_stub_runs_no_enable_sequence() {
    let (mut driver, home) = configured(Vec::new());
    let mut target = home;
    target[0] += 0.2;
    let frames = |d: &ActiveDriver<HwArm>| d.backend().driver().frame_loss().total();
    let mut t = T0;
    for seq in 1..=50 {
        let mut s = setpoint(seq, &target);
        s.daemon_incarnation = 5;
        s.reset_seq = u16::from(seq > 25);
        let before = frames(&driver);
        driver.apply(&s, t).expect("apply");
        if seq > 1 {
            // One bus cycle per millisecond, none more: an enable sequence would run
            // its cycles back to back at the reset.
            assert_eq!(frames(&driver) - before, 1, "setpoint {seq}");
        }
        t += MS;
    }
    let drives = driver.drives().unwrap();
    assert!(drives
        .iter()
        .all(|d| d.state == DriveState::OperationEnabled));
    assert!(
        drives[0].following_error_rad.abs() > 1e-6,
        "joint 1 still moving towards its target: {:?}",
        drives[0]
    );
}
