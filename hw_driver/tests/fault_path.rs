//! Faults of the stub reach the boundary as the non-fatal fault path: the
//! backend keeps running, the measured state carries the fault code and a
//! detail naming the drive, and a reset clears it.
use inchworm_backend::{Backend, BackendSetup, Driver};
use inchworm_hw::{HwBackend, Injection};
use inchworm_kinematics::{ArmModel, JointVector, World, JOINTS};
use inchworm_protocol::{FaultCode, Setpoint};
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
    let backend = HwBackend::simulated(vec![Injection::DriveFault {
        joint: 2,
        at: Duration::from_millis(50),
    }]);
    let mut driver = Driver::new(backend);
    let setup = BackendSetup::at_world_start(
        ArmModel::preset("default").expect("preset"),
        World::preset("default").expect("preset"),
    );
    let home = setup.initial.q;
    driver.configure(setup).expect("configure");
    driver.activate(T0).expect("activate");
    let mut t = T0;
    for seq in 1..=100 {
        driver.apply(&setpoint(seq, &home), t).expect("apply");
        t += MS;
    }
    let state = driver.read().expect("read");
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
