//! Truth checks of the physics model: what rigid bodies and a welded latch
//! must do whatever the controller does.
use inchworm_backend::conformance::hold_still;
use inchworm_backend::{ActiveDriver, BackendSetup, Driver, SimulatorQueries};
use inchworm_kinematics::{ArmEnd, ArmModel, Base, Chain, JointVector, Pose, World, JOINTS};
use inchworm_protocol::{FaultCode, Setpoint};
use inchworm_sim::{PhysicsArm, PhysicsBackend, PhysicsOptions};
use nalgebra::{Unit, Vector3};

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;

fn arm() -> ArmModel {
    ArmModel::preset("default").expect("default arm")
}

fn home(world: &World) -> JointVector {
    JointVector::from(world.home)
}

/// The default world plus a base exactly under end 1 at the start pose.
fn world_with_base_under_end1() -> World {
    let mut world = World::preset("default").expect("default world");
    let root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    let tip = root * Chain::new(&arm(), ArmEnd::End0).fk(&home(&world));
    let frame = tip * ArmEnd::End1.latch_offset().inverse();
    world.bases.push(Base {
        name: "under-end-1".to_string(),
        position: frame.translation.vector.into(),
        axis: Unit::new_normalize(frame.rotation * Vector3::z()),
    });
    world
}

fn driver(options: PhysicsOptions, world: World) -> ActiveDriver<PhysicsArm> {
    Driver::new(PhysicsBackend::with_options(options))
        .start(BackendSetup::at_world_start(arm(), world), T0)
        .expect("configure and activate")
}

fn distance(a: &Pose, b: &Pose) -> f64 {
    (a.translation.vector - b.translation.vector).norm() + a.rotation.angle_to(&b.rotation)
}

#[test]
fn a_free_floating_arm_with_motors_off_conserves_momentum() {
    let world = World::preset("default").expect("default world");
    let mut driver = driver(PhysicsOptions::default(), world.clone());
    let state = hold_still(
        &mut driver,
        &home(&world),
        [false, false],
        T0,
        T0 + 100 * MS,
    );
    assert!(!state.end(ArmEnd::End0).is_latched(), "end 0 let go");
    assert!(driver.backend().free_floating(), "the arm floats");
    driver.backend_mut().motors_off();
    driver.backend_mut().push_links(
        Vector3::new(0.02, -0.01, 0.03),
        Vector3::new(0.1, 0.2, -0.15),
    );
    // One step lets the joints make the pushed velocities consistent.
    driver.advance_to(T0 + 101 * MS).expect("advance");
    let (p0, l0) = driver.backend().momentum();
    driver.advance_to(T0 + 3_101 * MS).expect("advance");
    let (p1, l1) = driver.backend().momentum();
    let dp = (p1 - p0).norm() / p0.norm();
    let dl = (l1 - l0).norm() / l0.norm();
    println!("momentum: linear {p0:?} -> {p1:?} ({dp:.2e}), angular {l0:?} -> {l1:?} ({dl:.2e})");
    assert!(
        p0.norm() > 1e-3 && l0.norm() > 1e-4,
        "precondition: it moves"
    );
    assert!(
        dp < 1e-6,
        "linear momentum changed by {dp:.2e} of itself over 3 s"
    );
    assert!(
        dl < 1e-2,
        "angular momentum changed by {dl:.2e} of itself over 3 s"
    );
}

#[test]
fn a_still_arm_stays_still_and_a_latched_end_does_not_creep() {
    let world = World::preset("default").expect("default world");
    let mut driver = driver(PhysicsOptions::default(), world.clone());
    let q = home(&world);
    let settled = hold_still(&mut driver, &q, [true, false], T0, T0 + 500 * MS);
    let sim = driver.backend();
    let (end0, end1) = (
        sim.end_pose_in_world(ArmEnd::End0),
        sim.end_pose_in_world(ArmEnd::End1),
    );
    let later = hold_still(
        &mut driver,
        &q,
        [true, false],
        T0 + 500 * MS,
        T0 + 5_500 * MS,
    );
    let sim = driver.backend();
    let creep0 = distance(&end0, &sim.end_pose_in_world(ArmEnd::End0));
    let creep1 = distance(&end1, &sim.end_pose_in_world(ArmEnd::End1));
    println!(
        "over 5 s: end 0 moved {creep0:.2e}, end 1 {creep1:.2e}, joints {:.2e}",
        (later.q - settled.q).amax()
    );
    assert!(
        creep0 < 1e-6,
        "the latched end crept {creep0:.2e} (m + rad) in 5 s"
    );
    assert!(
        creep1 < 1e-5,
        "the free end of a still arm moved {creep1:.2e} in 5 s"
    );
    assert!(
        (later.q - settled.q).amax() < 1e-5,
        "the joints of a still arm moved"
    );
    assert!(
        driver.backend().kinetic_energy() < 1e-9,
        "a still arm has no kinetic energy"
    );
}

#[test]
fn double_support_stays_still_through_the_dwell_and_the_swap_makes_no_jump() {
    let world = world_with_base_under_end1();
    let new_base = world.bases.len() - 1;
    let mut driver = driver(PhysicsOptions::default(), world.clone());
    let q = home(&world);
    let latched = hold_still(&mut driver, &q, [true, true], T0, T0 + 200 * MS);
    assert_eq!(
        latched.end(ArmEnd::End1).latched_base,
        Some(new_base),
        "end 1 latched"
    );
    assert_eq!(
        latched.end(ArmEnd::End0).latched_base,
        Some(0),
        "end 0 latched"
    );
    let poses = |d: &ActiveDriver<PhysicsArm>| {
        [ArmEnd::End0, ArmEnd::End1].map(|e| d.backend().end_pose_in_world(e))
    };
    let start = poses(&driver);
    let mut worst_energy: f64 = 0.0;
    let mut t = T0 + 200 * MS;
    while t < T0 + 2_200 * MS {
        hold_still(&mut driver, &q, [true, true], t, t + 100 * MS);
        worst_energy = worst_energy.max(driver.backend().kinetic_energy());
        t += 100 * MS;
    }
    let dwell_end = poses(&driver);
    let drift = (0..2)
        .map(|i| distance(&start[i], &dwell_end[i]))
        .fold(0.0, f64::max);
    println!("dwell 2 s: drift {drift:.2e}, kinetic energy at most {worst_energy:.2e} J");
    assert!(drift < 1e-6, "double support drifted {drift:.2e}");
    assert!(
        worst_energy < 1e-9,
        "double support gained energy: {worst_energy:.2e} J"
    );

    // The swap: end 0 lets go; step by step nothing may jump.
    let mut before = driver.read();
    let mut worst_step: f64 = 0.0;
    let mut worst_speed: f64 = 0.0;
    for k in 0..200u64 {
        let now = t + k * MS;
        let state = hold_still(&mut driver, &q, [false, true], now, now + MS);
        worst_step = worst_step.max((state.q - before.q).amax());
        worst_speed = worst_speed.max(state.qd.amax());
        before = state;
    }
    assert_eq!(before.end(ArmEnd::End0).latched_base, None, "end 0 let go");
    assert_eq!(before.end(ArmEnd::End1).latched_base, Some(new_base));
    let after = poses(&driver);
    let moved = (0..2)
        .map(|i| distance(&dwell_end[i], &after[i]))
        .fold(0.0, f64::max);
    println!("swap: largest joint step {worst_step:.2e} rad/ms, speed {worst_speed:.2e} rad/s, ends moved {moved:.2e}");
    assert!(
        worst_step < 1e-6,
        "a joint jumped {worst_step:.2e} rad in one step at the swap"
    );
    assert!(
        worst_speed < 1e-3,
        "a joint sped to {worst_speed:.2e} rad/s at the swap"
    );
    assert!(moved < 1e-6, "an end moved {moved:.2e} at the swap");
}

#[test]
fn pulling_beyond_the_holding_force_breaks_the_latch_and_reports_it() {
    let world = World::preset("default").expect("default world");
    let options = PhysicsOptions::default();
    let q = home(&world);
    // Along the support base's axis, away from it.
    let direction = world.bases[0].axis.into_inner();

    // A gentle pull is held.
    let mut gentle = driver(options, world.clone());
    gentle
        .backend_mut()
        .set_external_force(ArmEnd::End0, direction * options.holding_force_n * 0.5);
    let held = hold_still(&mut gentle, &q, [true, false], T0, T0 + 500 * MS);
    assert_eq!(
        held.end(ArmEnd::End0).latched_base,
        Some(0),
        "half the holding force is held"
    );
    assert_eq!(held.fault, None);

    // Twice the holding force tears it off.
    let mut hard = driver(options, world.clone());
    hard.backend_mut()
        .set_external_force(ArmEnd::End0, direction * options.holding_force_n * 2.0);
    let torn = hold_still(&mut hard, &q, [true, false], T0, T0 + 100 * MS);
    assert_eq!(torn.end(ArmEnd::End0).latched_base, None, "the latch broke");
    let fault = torn.fault.expect("the drop is reported");
    assert_eq!(fault.code, FaultCode::LatchDropped);
    assert!(
        fault.detail.as_str().starts_with("end 0 tore off base 0"),
        "the detail says which end and base: {}",
        fault.detail
    );
    assert!(hard.backend().free_floating(), "nothing holds the arm now");
    // The fault stands until the daemon switches that magnet off.
    hard.backend_mut()
        .set_external_force(ArmEnd::End0, Vector3::zeros());
    let acknowledged = hold_still(&mut hard, &q, [false, false], T0 + 100 * MS, T0 + 110 * MS);
    // (The arm it tore loose flails, so the joints may well be off their
    // reference: a tracking fault may stand, the drop no longer does.)
    assert_ne!(
        acknowledged.fault.map(|f| f.code),
        Some(FaultCode::LatchDropped),
        "the drop is acknowledged by switching the magnet off"
    );
}

#[test]
fn a_payload_too_heavy_for_the_motors_is_a_tracking_fault_with_its_reason() {
    let world = World::preset("default").expect("default world");
    let mut heavy = arm();
    heavy.payload_kg = 100.0;
    let mut driver = Driver::new(PhysicsBackend::new())
        .start(BackendSetup::at_world_start(heavy, world.clone()), T0)
        .expect("configure and activate");
    let start = home(&world);
    let mut target = start;
    target[0] += 1.0;
    // A ramp at the velocity limit, as the daemon's transfer would ask.
    let mut fault = None;
    for k in 0..2_000u64 {
        let s = (k as f64 / 1_000.0).min(1.0);
        let q = start + (target - start) * s;
        let mut qd = [0.0; JOINTS];
        qd[0] = if s < 1.0 { 1.0 } else { 0.0 };
        let sp = Setpoint::new(k + 1, 0, q.into(), qd, [0.0; JOINTS], [true, false]);
        driver.apply(&sp, T0 + k * MS).expect("apply");
        if let Some(f) = driver.read().fault {
            fault = Some(f);
            break;
        }
    }
    let fault = fault.expect("a stalled joint is reported, never silent");
    assert_eq!(fault.code, FaultCode::TrackingError, "{}", fault.detail);
    assert!(
        fault.detail.as_str().contains("cannot move this load"),
        "the reason says why: {}",
        fault.detail
    );
}

#[test]
fn in_double_support_a_torn_latch_leaves_the_other_end_holding() {
    let world = world_with_base_under_end1();
    let new_base = world.bases.len() - 1;
    let options = PhysicsOptions::default();
    let q = home(&world);
    let mut driver = driver(options, world.clone());
    let both = hold_still(&mut driver, &q, [true, true], T0, T0 + 200 * MS);
    assert_eq!(both.end(ArmEnd::End1).latched_base, Some(new_base));
    // Pull end 1 off its base along the base's axis, a little beyond the
    // holding force, until it lets go (a hand that stops pulling then).
    let axis = world.bases[new_base].axis.into_inner();
    driver
        .backend_mut()
        .set_external_force(ArmEnd::End1, axis * options.holding_force_n * 1.2);
    let mut t = T0 + 200 * MS;
    let mut torn = both;
    while torn.end(ArmEnd::End1).is_latched() && t < T0 + 300 * MS {
        torn = hold_still(&mut driver, &q, [true, true], t, t + MS);
        t += MS;
    }
    driver
        .backend_mut()
        .set_external_force(ArmEnd::End1, Vector3::zeros());
    assert_eq!(torn.end(ArmEnd::End1).latched_base, None, "end 1 let go");
    assert_eq!(
        torn.end(ArmEnd::End0).latched_base,
        Some(0),
        "end 0 still holds"
    );
    let fault = torn.fault.expect("the drop is reported");
    assert_eq!(fault.code, FaultCode::LatchDropped);
    assert!(
        fault.detail.as_str().starts_with("end 1 tore off"),
        "{}",
        fault.detail
    );
    assert!(!driver.backend().free_floating());
    // The daemon's reaction (holding on end 0, end 1's magnet off) acknowledges it.
    let after = hold_still(&mut driver, &q, [true, false], t, t + 10 * MS);
    assert_ne!(
        after.fault.map(|f| f.code),
        Some(FaultCode::LatchDropped),
        "acknowledged by switching end 1's magnet off"
    );
    assert_eq!(after.end(ArmEnd::End0).latched_base, Some(0));
}
