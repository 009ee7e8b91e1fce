//! Behaviour of the kinematic backend beyond the conformance suite: exact
//! velocity clamping and watchdog timing, latching on a real base of the
//! default world reached by inverse kinematics, the support swap, floating.
use inchworm_kinematics::{
    solve_closed_form, ArmEnd, ArmModel, Chain, JointVector, LockedJoint, Pose, World, JOINTS,
};
use inchworm_protocol::{Setpoint, SetpointVerdict};
use inchworm_sim::{
    capturing_base, Backend, BackendSetup, KinematicBackend, KinematicOptions, MeasuredState,
};

const MS: u64 = 1_000_000;
const T0: u64 = 5_000 * MS;

fn arm() -> ArmModel {
    ArmModel::preset("default").expect("default arm")
}

fn world() -> World {
    World::preset("default").expect("default world")
}

fn active_backend(world: World) -> KinematicBackend {
    let mut backend = KinematicBackend::configured(
        BackendSetup::at_world_start(arm(), world),
        KinematicOptions::default(),
    )
    .expect("configure succeeds");
    backend.activate(T0).expect("activate succeeds");
    backend
}

fn setpoint(seq: u64, q: &JointVector, magnets: [bool; 2]) -> Setpoint {
    let mut array = [0.0; JOINTS];
    array.copy_from_slice(q.as_slice());
    Setpoint::new(seq, 0, array, [0.0; JOINTS], [0.0; JOINTS], magnets)
}

/// Send `q` every millisecond over `[from, to)`; return the state at `to`.
fn hold_setpoint(
    backend: &mut KinematicBackend,
    q: &JointVector,
    magnets: [bool; 2],
    from: u64,
    to: u64,
) -> MeasuredState {
    let mut t = from;
    while t < to {
        assert_eq!(
            backend.write(&setpoint(t, q, magnets), t),
            Ok(SetpointVerdict::Applied)
        );
        t += MS;
    }
    backend.read(to).expect("read succeeds")
}

fn distance(a: &Pose, b: &Pose) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// Joint positions that put end 1 latched on `world.bases[index]`, by
/// closed-form IK from end 0 at the world's start; trying a few rolls and
/// locked-joint values.
fn joints_latching_end1_on(world: &World, index: usize) -> (JointVector, Pose) {
    let arm = arm();
    let chain = Chain::new(&arm, ArmEnd::End0);
    let root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    let home = JointVector::from(world.home);
    let mut best: Option<(f64, JointVector, Pose)> = None;
    for roll_step in 0..16 {
        let roll = roll_step as f64 * std::f64::consts::PI / 8.0;
        let target = world.bases[index].frame(roll) * ArmEnd::End1.latch_offset();
        let in_root = root.inverse() * target;
        for lock_step in -4..=4 {
            let lock = home[0] + lock_step as f64 * 0.25;
            if let Ok(solutions) =
                solve_closed_form(&chain, &arm.limits, &in_root, LockedJoint::Base(lock))
            {
                for q in solutions.as_slice() {
                    let cost = (q - home).norm();
                    if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                        best = Some((cost, *q, target));
                    }
                }
            }
        }
    }
    let (_, q, target) = best.expect("some IK branch reaches the base");
    (q, target)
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
    let state = hold_setpoint(&mut backend, &target, [true, false], T0, T0 + 100 * MS);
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
        .write(&setpoint(1, &target, [true, false]), T0)
        .expect("write");
    let state = backend.read(T0 + 1_000 * MS).expect("read");
    let timeout_s = KinematicOptions::DEFAULT_HOLD_TIMEOUT_NS as f64 * 1e-9;
    let expected = (arm.limits[0].max_velocity * timeout_s).min((far - home[0]).abs());
    assert!(((state.q[0] - home[0]).abs() - expected).abs() < 1e-9);
    assert_eq!(state.qd[0], 0.0);
}

#[test]
fn end_one_latches_on_the_second_base_of_the_default_world_when_driven_there_by_ik() {
    let world = world();
    let (q, target) = joints_latching_end1_on(&world, 1);
    let mut backend = active_backend(world);
    let arrived = hold_setpoint(&mut backend, &q, [true, false], T0, T0 + 20_000 * MS);
    assert!(
        (arrived.q - q).amax() < 1e-9,
        "the arm reaches the IK solution"
    );
    let pose = backend.end_pose_in_world(ArmEnd::End1).expect("pose");
    assert!(
        distance(&pose, &target) < 1e-6,
        "end 1 is on the base: off by {} m",
        distance(&pose, &target)
    );
    let latched = hold_setpoint(
        &mut backend,
        &q,
        [true, true],
        T0 + 20_000 * MS,
        T0 + 20_100 * MS,
    );
    assert_eq!(latched.end(ArmEnd::End1).latched_base, Some(1));
    assert_eq!(latched.end(ArmEnd::End0).latched_base, Some(0));
}

#[test]
fn the_root_moves_to_the_other_end_when_the_support_releases_in_double_support() {
    let world = world();
    let (q, _) = joints_latching_end1_on(&world, 1);
    let mut backend = active_backend(world.clone());
    hold_setpoint(&mut backend, &q, [true, false], T0, T0 + 20_000 * MS);
    hold_setpoint(
        &mut backend,
        &q,
        [true, true],
        T0 + 20_000 * MS,
        T0 + 20_100 * MS,
    );
    let end0_before = backend.end_pose_in_world(ArmEnd::End0).expect("pose");
    let end1_before = backend.end_pose_in_world(ArmEnd::End1).expect("pose");

    let released = hold_setpoint(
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
    assert!(!released.free_floating);
    assert_eq!(backend.root(), Some(ArmEnd::End1), "end 1 is now the root");
    let end0_after = backend.end_pose_in_world(ArmEnd::End0).expect("pose");
    assert!(
        distance(&end0_before, &end0_after) < 1e-9,
        "the swap itself moves nothing"
    );

    let mut moved = q;
    moved[3] += 0.05;
    hold_setpoint(
        &mut backend,
        &moved,
        [false, true],
        T0 + 20_200 * MS,
        T0 + 21_200 * MS,
    );
    let end1_after = backend.end_pose_in_world(ArmEnd::End1).expect("pose");
    let end0_moved = backend.end_pose_in_world(ArmEnd::End0).expect("pose");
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
    let end1_before = backend.end_pose_in_world(ArmEnd::End1).expect("pose");
    let state = hold_setpoint(&mut backend, &home, [false, false], T0, T0 + 100 * MS);
    assert!(
        state.free_floating,
        "neither end is latched: reported floating"
    );
    assert_eq!(state.end(ArmEnd::End0).latched_base, None);
    let end1_after = backend.end_pose_in_world(ArmEnd::End1).expect("pose");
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
