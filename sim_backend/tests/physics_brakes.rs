//! The physics backend's joint brakes: engaged, they hold the arm against a torque
//! below the arm file's brake torque, slip beyond it, and released, the motors hold
//! from where the arm stands (no jump back to where the brakes were engaged).
use inchworm_backend::{ActiveDriver, BackendSetup, Driver, MeasuredState};
use inchworm_kinematics::{ArmEnd, ArmModel, JointVector, World};
use inchworm_protocol::Setpoint;
use inchworm_sim::{PhysicsArm, PhysicsBackend};
use nalgebra::Vector3;

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;

fn setpoint(seq: u64, q: &JointVector, brakes: bool) -> Setpoint {
    let mut sp = Setpoint::new(seq, 0, (*q).into(), [0.0; 7], [0.0; 7], [true, false]);
    sp.brakes = brakes as u8;
    sp
}

/// Sends the still setpoint `q` (brakes as given) every millisecond over `[from, to)`.
fn send(
    driver: &mut ActiveDriver<PhysicsArm>,
    q: &JointVector,
    brakes: bool,
    from: u64,
    to: u64,
) -> MeasuredState {
    let mut t = from;
    while t < to {
        driver.apply(&setpoint(t / MS, q, brakes), t).unwrap();
        t += MS;
    }
    driver.advance_to(to).unwrap();
    driver.read()
}

fn braked_arm_pulled_with(force_n: f64, arm: ArmModel) -> (JointVector, MeasuredState) {
    let world = World::preset("default").unwrap();
    let mut driver = Driver::new(PhysicsBackend::new())
        .start(BackendSetup::at_world_start(arm, world.clone()), T0)
        .expect("configure and activate");
    let q = JointVector::from(world.home);
    let engaged = send(&mut driver, &q, true, T0, T0 + 20 * MS);
    assert!(engaged.brakes_engaged, "the backend reports its brakes on");
    driver
        .backend_mut()
        .set_external_force(ArmEnd::End1, Vector3::new(0.0, force_n, 0.0));
    let after = send(&mut driver, &q, true, T0 + 20 * MS, T0 + 1_020 * MS);
    (engaged.q, after)
}

fn largest_move(a: &JointVector, b: &JointVector) -> f64 {
    (a - b).amax()
}

#[test]
fn brakes_hold_a_pull_below_their_torque_and_slip_beyond_it() {
    // 2 N on the free end: at most about 1.6 N m on any joint, well below 20 N m.
    let (engaged, held) = braked_arm_pulled_with(2.0, ArmModel::preset("default").unwrap());
    let moved = largest_move(&engaged, &held.q);
    println!("2 N on end 1, brakes of 20 N m: the joints moved at most {moved:.2e} rad in 1 s");
    assert!(moved < 2e-3, "held within 2 mrad, moved {moved} rad");
    assert!(held.ends[0].is_latched(), "the support holds");

    // The same pull on brakes of 0.2 N m: they slip, and the arm turns.
    let mut weak = ArmModel::preset("default").unwrap();
    weak.brake_torques_nm = [0.2; 7];
    let (engaged, slipped) = braked_arm_pulled_with(2.0, weak);
    let moved = largest_move(&engaged, &slipped.q);
    println!("2 N on end 1, brakes of 0.2 N m: the joints moved {moved:.3} rad in 1 s");
    assert!(moved > 0.05, "weak brakes slip: moved only {moved} rad");
    assert!(slipped.ends[0].is_latched(), "the support still holds");
}

#[test]
fn released_brakes_hand_over_to_the_motors_where_the_arm_stands() {
    let mut weak = ArmModel::preset("default").unwrap();
    weak.brake_torques_nm = [0.2; 7];
    let world = World::preset("default").unwrap();
    let mut driver = Driver::new(PhysicsBackend::new())
        .start(BackendSetup::at_world_start(weak, world.clone()), T0)
        .expect("configure and activate");
    let q0 = JointVector::from(world.home);
    send(&mut driver, &q0, true, T0, T0 + 20 * MS);
    driver
        .backend_mut()
        .set_external_force(ArmEnd::End1, Vector3::new(0.0, 2.0, 0.0));
    send(&mut driver, &q0, true, T0 + 20 * MS, T0 + 520 * MS);
    driver
        .backend_mut()
        .set_external_force(ArmEnd::End1, Vector3::zeros());
    // Let the slipping arm come to rest in the brakes.
    let rest = send(&mut driver, &q0, true, T0 + 520 * MS, T0 + 1_520 * MS);
    assert!(
        largest_move(&q0, &rest.q) > 0.02,
        "precondition: it slipped"
    );
    // Released, with the daemon's setpoint at the measured joints (as after a reset).
    let released = send(
        &mut driver,
        &rest.q,
        false,
        T0 + 1_520 * MS,
        T0 + 2_020 * MS,
    );
    assert!(!released.brakes_engaged);
    let drift = largest_move(&rest.q, &released.q);
    assert!(
        drift < 2e-3,
        "the motors take over where the arm is: moved {drift} rad"
    );
    assert_eq!(released.fault, None);
}
