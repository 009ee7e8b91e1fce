//! The master-side driver over the simulated bus: enabling from every start
//! state, quantised positions, following error to fault and reset, frame
//! loss tolerated and counted under the limit and a fault over it, enable
//! timeouts naming the drive, the latch sensor as the only latch evidence.
use inchworm_backend::BackendSetup;
use inchworm_hw::bus::cia402_state::ALL_POWER_STATES;
use inchworm_hw::bus::encoder::EncoderScale;
use inchworm_hw::bus::object_dictionary::{ERROR_FOLLOWING, ERROR_INJECTED};
use inchworm_hw::bus::process_image::ProcessImage;
use inchworm_hw::{
    ArmDriver, Command, DriverError, DriverFault, DriverOptions, Fieldbus, Injection, PowerState,
    SimulatedBus, FRAME_LOSS_LIMIT,
};
use inchworm_kinematics::{ArmEnd, ArmModel, JointVector, World, JOINTS};
use std::time::Duration;

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;

fn setup() -> BackendSetup {
    BackendSetup::at_world_start(
        ArmModel::preset("default").expect("preset"),
        World::preset("default").expect("preset"),
    )
}

fn home() -> JointVector {
    setup().initial.q
}

fn driver(injections: Vec<Injection>) -> ArmDriver<SimulatedBus> {
    ArmDriver::configure(
        DriverOptions::default(),
        &mut SimulatedBus::opener(injections),
        &setup(),
    )
    .expect("configure")
}

fn active_driver(injections: Vec<Injection>) -> ArmDriver<SimulatedBus> {
    let mut driver = driver(injections);
    driver.activate(T0).expect("activate");
    driver
}

/// Send `q` every millisecond from `from` to `to` (exclusive) as the daemon would.
fn send(driver: &mut ArmDriver<SimulatedBus>, q: &JointVector, from: u64, to: u64) {
    let mut t = from;
    while t < to {
        driver.advance(t).expect("time goes forward");
        driver.apply(q, [true, false], t);
        t += MS;
    }
    driver.advance(to).expect("time goes forward");
}

fn states(driver: &ArmDriver<SimulatedBus>) -> [PowerState; JOINTS] {
    driver.drive_status().map(|d| d.state)
}

/// A simulated bus whose drives have been brought into `state` by hand,
/// their targets kept at their actual positions.
fn bus_in_state(setup: &BackendSetup, state: PowerState) -> SimulatedBus {
    let mut bus = SimulatedBus::new(
        &setup.arm,
        &setup.world,
        &setup.initial,
        inchworm_hw::CycleTime::DEFAULT,
    );
    let mut image = ProcessImage::default();
    let mut cycle = |bus: &mut SimulatedBus, command: Command| {
        for joint in 0..JOINTS {
            image.drive_outputs[joint].controlword = command.controlword();
            image.drive_outputs[joint].mode = 8;
            image.drive_outputs[joint].target_position = image.drive_inputs[joint].position_actual;
        }
        image.magnet_outputs[0].coil = true;
        bus.exchange(&mut image);
        // The first frame only reads the positions; repeat so targets are right.
        for joint in 0..JOINTS {
            image.drive_outputs[joint].target_position = image.drive_inputs[joint].position_actual;
        }
    };
    let mut path = vec![Command::DisableVoltage; 4];
    match state {
        PowerState::NotReadyToSwitchOn => return bus,
        PowerState::SwitchOnDisabled => {}
        PowerState::ReadyToSwitchOn => path.push(Command::Shutdown),
        PowerState::SwitchedOn => path.extend([Command::Shutdown, Command::SwitchOn]),
        _ => path.extend([
            Command::Shutdown,
            Command::SwitchOn,
            Command::EnableOperation,
            Command::EnableOperation,
        ]),
    }
    if state == PowerState::QuickStopActive {
        path.push(Command::QuickStop);
    }
    for command in path {
        cycle(&mut bus, command);
    }
    if state.is_fault() {
        for joint in 0..JOINTS {
            bus.inject(Injection::DriveFault {
                joint,
                at: Duration::ZERO,
            });
        }
        if state == PowerState::Fault {
            cycle(&mut bus, Command::EnableOperation);
            cycle(&mut bus, Command::EnableOperation);
        }
    }
    bus
}

#[test]
fn enabling_reaches_operation_enabled_from_every_start_state_without_a_jump() {
    for start in ALL_POWER_STATES {
        let mut opener: inchworm_hw::master::arm_driver::BusOpener<SimulatedBus> =
            Box::new(move |setup, _| {
                let bus = bus_in_state(setup, start);
                let reached = PowerState::from_statusword(bus.drive(0).inputs().statusword);
                // A pending fault becomes the reaction on the next cycle.
                if start != PowerState::FaultReactionActive {
                    assert_eq!(reached, start, "precondition: the drives are in {start}");
                }
                Ok(bus)
            });
        let mut driver = ArmDriver::configure(DriverOptions::default(), &mut opener, &setup())
            .expect("configure");
        let before = driver.bus().true_joints();
        driver
            .activate(T0)
            .unwrap_or_else(|e| panic!("enabling from {start}: {e}"));
        assert_eq!(
            states(&driver),
            [PowerState::OperationEnabled; JOINTS],
            "from {start}"
        );
        // Hold for 100 ms: nothing moves, enabling did not jump.
        driver.advance(T0 + 100 * MS).expect("forward");
        let after = driver.bus().true_joints();
        let count = EncoderScale::STUB.rad_per_count();
        assert!(
            (after - before).amax() <= count,
            "enabling from {start} moved the arm by {} rad",
            (after - before).amax()
        );
        assert!(
            driver.fault().is_none(),
            "from {start}: {:?}",
            driver.fault()
        );
    }
}

#[test]
fn positions_are_quantised_within_one_count() {
    let mut driver = active_driver(vec![]);
    let count = EncoderScale::STUB.rad_per_count();
    let mut target = home();
    // Offsets that fall between counts.
    for joint in 0..JOINTS {
        target[joint] += 0.01 + count * (0.137 + 0.1 * joint as f64);
    }
    send(&mut driver, &target, T0, T0 + 500 * MS);
    let measured = driver.reading().q;
    for joint in 0..JOINTS {
        let off = (measured[joint] - target[joint]).abs();
        assert!(
            off <= count,
            "joint {} off by {off} rad, one count is {count}",
            joint + 1
        );
    }
    assert!(
        (measured - target).amax() > 0.0,
        "between-count targets are not reported exactly"
    );
}

#[test]
fn the_actual_position_lags_the_target_while_moving() {
    let mut driver = active_driver(vec![]);
    let mut target = home();
    target[2] += 0.5;
    send(&mut driver, &target, T0, T0 + 200 * MS);
    let status = driver.drive_status();
    let measured = driver.reading();
    assert!(
        measured.qd[2] > 0.5,
        "joint 3 moves ({} rad/s)",
        measured.qd[2]
    );
    assert!(measured.q[2] < target[2], "and has not arrived");
    assert_eq!(status[2].state, PowerState::OperationEnabled);
}

#[test]
fn a_following_error_faults_the_drive_quick_stops_the_others_and_holds() {
    let mut driver = active_driver(vec![Injection::EncoderStuck {
        joint: 3,
        at: Duration::ZERO,
    }]);
    let mut target = home();
    target[3] += 0.8;
    send(&mut driver, &target, T0, T0 + 300 * MS);
    let fault = *driver.fault().expect("a fault");
    assert!(
        matches!(
            fault,
            DriverFault::Drive {
                joint: 3,
                error_code: ERROR_FOLLOWING,
                ..
            }
        ),
        "{fault:?}"
    );
    assert_eq!(fault.code(), inchworm_protocol::FaultCode::DriveFault);
    assert!(fault.to_string().contains("joint 4"), "{fault}");
    let status = states(&driver);
    assert!(status[3].is_fault());
    for (joint, state) in status.iter().enumerate().filter(|(j, _)| *j != 3) {
        assert_eq!(*state, PowerState::QuickStopActive, "joint {}", joint + 1);
    }
    // The arm holds: more setpoints change nothing.
    let held = driver.bus().true_joints();
    let mut other = home();
    other[0] += 0.3;
    send(&mut driver, &other, T0 + 300 * MS, T0 + 600 * MS);
    assert_eq!(driver.bus().true_joints(), held);
    let measured = driver.reading();
    assert_eq!(
        measured.ends[0].latched_base,
        Some(0),
        "the support stays latched"
    );
}

#[test]
fn a_reset_clears_a_drive_fault_and_a_new_motion_succeeds() {
    let mut driver = active_driver(vec![Injection::DriveFault {
        joint: 1,
        at: Duration::from_millis(60),
    }]);
    let mut target = home();
    target[1] += 0.2;
    send(&mut driver, &target, T0, T0 + 200 * MS);
    let fault = *driver.fault().expect("a fault");
    assert!(
        matches!(
            fault,
            DriverFault::Drive {
                joint: 1,
                error_code: ERROR_INJECTED,
                ..
            }
        ),
        "{fault:?}"
    );
    let stopped_at = driver.reading().q;
    assert!(
        (stopped_at[1] - target[1]).abs() > 0.05,
        "the fault stopped the motion short of the target"
    );

    driver.reset(T0 + 200 * MS).expect("reset");
    assert!(driver.fault().is_none());
    assert_eq!(states(&driver), [PowerState::OperationEnabled; JOINTS]);
    // No goal resumes by itself: without new setpoints, nothing moves.
    let t = T0 + 300 * MS;
    driver.advance(t).expect("forward");
    let after_reset = driver.reading().q;
    assert!((after_reset - stopped_at).amax() <= EncoderScale::STUB.rad_per_count());
    send(&mut driver, &target, t, t + 600 * MS);
    let reached = driver.reading().q;
    assert!(
        (reached[1] - target[1]).abs() <= EncoderScale::STUB.rad_per_count(),
        "a new motion after the reset reaches its target"
    );
}

#[test]
fn frame_loss_under_the_limit_is_tolerated_and_counted() {
    let mut driver = active_driver(vec![Injection::FrameLoss { rate: 0.2 }]);
    let mut target = home();
    target[0] += 0.3;
    send(&mut driver, &target, T0, T0 + 2_000 * MS);
    assert!(driver.fault().is_none(), "{:?}", driver.fault());
    let lost = driver.frame_loss().total_lost();
    let bus_lost = driver.bus().frames_lost();
    assert!(
        lost > 200,
        "about a fifth of 2000 frames lost, counted {lost}"
    );
    assert_eq!(lost, bus_lost, "every frame the bus lost is counted");
    let reached = driver.reading().q;
    assert!((reached[0] - target[0]).abs() <= EncoderScale::STUB.rad_per_count());
}

#[test]
fn frame_loss_over_the_limit_is_a_bus_fault() {
    let mut driver = active_driver(vec![]);
    send(&mut driver, &home(), T0, T0 + 20 * MS);
    driver.bus_mut().inject(Injection::FrameLoss { rate: 1.0 });
    send(&mut driver, &home(), T0 + 20 * MS, T0 + 20 * MS + 9 * MS);
    assert!(
        driver.fault().is_none(),
        "nine frames in a row are tolerated"
    );
    send(&mut driver, &home(), T0 + 29 * MS, T0 + 40 * MS);
    assert_eq!(
        driver.fault(),
        Some(&DriverFault::BusLost {
            consecutive: FRAME_LOSS_LIMIT
        })
    );
    driver.bus_mut().inject(Injection::FrameLoss { rate: 0.0 });
    send(&mut driver, &home(), T0 + 40 * MS, T0 + 60 * MS);
    for state in states(&driver) {
        assert_eq!(
            state,
            PowerState::QuickStopActive,
            "the quick stop reaches the drives once frames return"
        );
    }
    driver.reset(T0 + 60 * MS).expect("reset");
    assert!(driver.fault().is_none());
}

#[test]
fn an_enable_timeout_names_the_drive_that_did_not_follow() {
    let mut driver = driver(vec![Injection::DriveStuck { joint: 4 }]);
    let error = driver
        .activate(T0)
        .expect_err("joint 5 never becomes ready");
    assert!(
        matches!(
            error,
            DriverError::EnableTimeout {
                joint: 4,
                state: PowerState::NotReadyToSwitchOn,
                ..
            }
        ),
        "{error:?}"
    );
    let text = error.to_string();
    assert!(
        text.contains("joint 5") && text.contains("not ready to switch on"),
        "{text}"
    );
}

#[test]
fn a_dead_latch_sensor_on_the_support_is_a_latch_dropped_fault() {
    let mut driver = active_driver(vec![]);
    send(&mut driver, &home(), T0, T0 + 20 * MS);
    driver
        .bus_mut()
        .inject(Injection::LatchSensorDead { end: ArmEnd::End0 });
    send(&mut driver, &home(), T0 + 20 * MS, T0 + 40 * MS);
    assert_eq!(
        driver.fault(),
        Some(&DriverFault::LatchDropped { end: ArmEnd::End0 })
    );
    assert!(
        driver.bus().plant().latched_base(ArmEnd::End0).is_some(),
        "physically the end is still latched; only the sensor is dead"
    );
}

#[test]
fn the_magnet_status_shows_coil_sensor_and_current() {
    let driver = active_driver(vec![]);
    let [end0, end1] = driver.magnet_status();
    assert!(
        end0.coil && end0.sensor && end0.current_ma > 1_000,
        "{end0:?}"
    );
    assert!(
        !end1.coil && !end1.sensor && end1.current_ma == 0,
        "{end1:?}"
    );
}
