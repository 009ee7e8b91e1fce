//! Behaviour of the kinematic backend beyond the conformance suite: exact
//! velocity clamping and watchdog timing, latching on a base reached by closed-form
//! inverse kinematics, the support swap, floating.
use inchworm_backend::conformance::{hold_still, read_at};
use inchworm_backend::{
    ActiveDriver, BackendSetup, Driver, SimulatorQueries, DEFAULT_HOLD_TIMEOUT_NS,
};
use inchworm_kinematics::{
    capturing_base, solve_closed_form, ArmEnd, ArmModel, Base, Chain, JointVector, LockedJoint,
    Pose, World, JOINTS,
};
use inchworm_protocol::Setpoint;
use inchworm_sim::{KinematicArm, KinematicBackend};
use nalgebra::{Unit, Vector3};

const MS: u64 = 1_000_000;
const T0: u64 = 5_000 * MS;

fn arm() -> ArmModel {
    ArmModel::preset("default").expect("default arm")
}

fn world() -> World {
    World::preset("default").expect("default world")
}

fn active_backend(world: World) -> ActiveDriver<KinematicArm> {
    Driver::new(KinematicBackend::new())
        .start(BackendSetup::at_world_start(arm(), world), T0)
        .expect("configure and activate")
}

fn setpoint(seq: u64, q: &JointVector, magnets: [bool; 2]) -> Setpoint {
    let mut array = [0.0; JOINTS];
    array.copy_from_slice(q.as_slice());
    Setpoint::new(seq, 0, array, [0.0; JOINTS], [0.0; JOINTS], magnets)
}

fn distance(a: &Pose, b: &Pose) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// A copy of the default world with a second base where end 1 would be
/// latched at a reachable joint vector away from home; returns the world,
/// joints found by closed-form IK that latch end 1 on that base, and end 1's
/// latch pose there. The IK runs from end 0 at the world's start.
fn world_with_base_reached_by_ik() -> (World, JointVector, Pose) {
    let arm = arm();
    let mut world = world();
    let chain = Chain::new(&arm, ArmEnd::End0);
    let root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    let home = JointVector::from(world.home);
    let goal = JointVector::from_fn(|i, _| {
        let limits = arm.limits[i];
        (home[i] + [0.3, 0.6, -0.9, 0.8, 0.5, -0.4, 0.2][i])
            .clamp(limits.min + 0.01, limits.max - 0.01)
    });
    let target = root * chain.fk(&goal);
    let base_frame = target * ArmEnd::End1.latch_offset().inverse();
    world.bases.push(Base {
        name: "reached-by-ik".to_string(),
        position: base_frame.translation.vector.into(),
        axis: Unit::new_normalize(base_frame.rotation * Vector3::z()),
    });
    let solutions = solve_closed_form(
        &chain,
        &arm.limits,
        &(root.inverse() * target),
        LockedJoint::Base(goal[0]),
    )
    .expect("closed-form IK reaches a pose made by FK");
    let q = solutions
        .as_slice()
        .iter()
        .min_by(|a, b| (*a - home).norm().total_cmp(&(*b - home).norm()))
        .copied()
        .expect("at least one branch");
    (world, q, target)
}

#[test]
fn a_jump_in_the_setpoint_is_followed_exactly_at_the_velocity_limit() {
    let world = world();
    let arm = arm();
    let mut backend = active_backend(world.clone());
    let home = JointVector::from(world.home);
    let mut target = home;
    let room_up = arm.limits[0].max - home[0];
    target[0] += if room_up > 0.5 { 0.5 } else { -0.5 };
    let state = hold_still(&mut backend, &target, [true, false], T0, T0 + 100 * MS);
    let expected = (arm.limits[0].max_velocity * 0.1).min(0.5);
    assert!(
        ((state.q[0] - home[0]).abs() - expected).abs() < 1e-9,
        "moved {} rad",
        (state.q[0] - home[0]).abs()
    );
    assert_eq!(
        state.q.rows(1, JOINTS - 1),
        home.rows(1, JOINTS - 1),
        "the other joints stay put"
    );
}

#[test]
fn the_watchdog_stops_the_arm_exactly_one_hold_timeout_after_the_last_setpoint() {
    let world = world();
    let arm = arm();
    let mut backend = active_backend(world.clone());
    let home = JointVector::from(world.home);
    let mut target = home;
    let far = if arm.limits[0].max - home[0] > home[0] - arm.limits[0].min {
        arm.limits[0].max
    } else {
        arm.limits[0].min
    };
    target[0] = far;
    backend
        .apply(&setpoint(1, &target, [true, false]), T0)
        .expect("write");
    let state = read_at(&mut backend, T0 + 1_000 * MS);
    let timeout_s = DEFAULT_HOLD_TIMEOUT_NS as f64 * 1e-9;
    let expected = (arm.limits[0].max_velocity * timeout_s).min((far - home[0]).abs());
    assert!(((state.q[0] - home[0]).abs() - expected).abs() < 1e-9);
    assert_eq!(state.qd[0], 0.0);
}

#[test]
fn end_one_latches_on_a_base_it_is_driven_to_by_closed_form_ik() {
    let (world, q, target) = world_with_base_reached_by_ik();
    let new_base = world.bases.len() - 1;
    let mut backend = active_backend(world);
    let arrived = hold_still(&mut backend, &q, [true, false], T0, T0 + 20_000 * MS);
    assert!(
        (arrived.q - q).amax() < 1e-9,
        "the arm reaches the IK solution"
    );
    let pose = backend.backend().end_pose_in_world(ArmEnd::End1);
    assert!(
        distance(&pose, &target) < 1e-6,
        "end 1 is on the base: off by {} m",
        distance(&pose, &target)
    );
    let latched = hold_still(
        &mut backend,
        &q,
        [true, true],
        T0 + 20_000 * MS,
        T0 + 20_100 * MS,
    );
    assert_eq!(latched.end(ArmEnd::End1).latched_base, Some(new_base));
    assert_eq!(latched.end(ArmEnd::End0).latched_base, Some(0));
}

#[test]
fn the_root_moves_to_the_other_end_when_the_support_releases_in_double_support() {
    let (world, q, _) = world_with_base_reached_by_ik();
    let mut backend = active_backend(world);
    hold_still(&mut backend, &q, [true, false], T0, T0 + 20_000 * MS);
    hold_still(
        &mut backend,
        &q,
        [true, true],
        T0 + 20_000 * MS,
        T0 + 20_100 * MS,
    );
    let end0_before = backend.backend().end_pose_in_world(ArmEnd::End0);
    let end1_before = backend.backend().end_pose_in_world(ArmEnd::End1);

    let released = hold_still(
        &mut backend,
        &q,
        [false, true],
        T0 + 20_100 * MS,
        T0 + 20_200 * MS,
    );
    assert_eq!(
        released.end(ArmEnd::End0).latched_base,
        None,
        "end 0 let go"
    );
    assert!(!backend.backend().free_floating());
    assert_eq!(
        backend.backend().root(),
        ArmEnd::End1,
        "end 1 is now the root"
    );
    let end0_after = backend.backend().end_pose_in_world(ArmEnd::End0);
    assert!(
        distance(&end0_before, &end0_after) < 1e-9,
        "the swap itself moves nothing"
    );

    let mut moved = q;
    moved[3] += 0.05;
    hold_still(
        &mut backend,
        &moved,
        [false, true],
        T0 + 20_200 * MS,
        T0 + 21_200 * MS,
    );
    let end1_after = backend.backend().end_pose_in_world(ArmEnd::End1);
    let end0_moved = backend.backend().end_pose_in_world(ArmEnd::End0);
    assert!(
        distance(&end1_before, &end1_after) < 1e-12,
        "the new support stays where it latched"
    );
    assert!(
        distance(&end0_before, &end0_moved) > 1e-4,
        "the old support now swings"
    );
}

#[test]
fn releasing_the_only_latched_end_leaves_the_arm_floating_where_it_was() {
    let world = world();
    let mut backend = active_backend(world.clone());
    let home = JointVector::from(world.home);
    let end1_before = backend.backend().end_pose_in_world(ArmEnd::End1);
    let state = hold_still(&mut backend, &home, [false, false], T0, T0 + 100 * MS);
    assert!(
        backend.backend().free_floating(),
        "neither end is latched: reported floating"
    );
    assert_eq!(state.end(ArmEnd::End0).latched_base, None);
    let end1_after = backend.backend().end_pose_in_world(ArmEnd::End1);
    assert!(
        distance(&end1_before, &end1_after) < 1e-12,
        "the last root pose is kept"
    );
}

#[test]
fn a_base_held_by_one_end_never_captures_the_other() {
    let world = world();
    let root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    assert_eq!(
        capturing_base(&world, ArmEnd::End0, &root, None),
        Some(0),
        "end 0 is inside the first base's envelope"
    );
    assert_eq!(
        capturing_base(&world, ArmEnd::End0, &root, Some(0)),
        None,
        "but not once that base is occupied"
    );
}
