//! The conformance suite every [`Backend`] must pass, written once and
//! generic over the backend. Each check is a public function taking a
//! factory of *unconfigured* backends; [`run_all`] runs them all. A failed
//! check panics with a message saying what the backend did wrong, so the
//! functions are meant to be called from `#[test]`s.
//!
//! The suite uses the built-in `default` arm and world. Where it needs a base
//! at a particular place (to latch on, or just outside the envelope), it adds
//! one to a copy of the world, placed from the forward kinematics of the
//! world's start pose, computed here, independently of the backend.
//!
//! Expectations on timing, so that any reasonable backend fits: the latch
//! settle time is above zero and below 500 ms; the command watchdog holds the
//! arm within 250 ms of the last setpoint.
use crate::backend::{Backend, BackendSetup, MeasuredState};
use crate::error::BackendError;
use inchworm_kinematics::{ArmEnd, ArmModel, Base, Chain, JointVector, Pose, World, JOINTS};
use inchworm_protocol::{Setpoint, SetpointVerdict, PROTOCOL_VERSION};
use nalgebra::{Unit, UnitQuaternion, Vector3};

const MS: u64 = 1_000_000;
/// Time of activation in every check (any non-zero origin will do).
const T0: u64 = 1_000 * MS;
/// The daemon's nominal period.
const PERIOD: u64 = MS;
/// Tolerance on positions that must be reached or kept (rad).
const JOINT_TOLERANCE: f64 = 1e-6;

/// Run every check on backends made by `make`.
pub fn run_all<B: Backend>(make: impl Fn() -> B) {
    enforces_the_lifecycle(&make);
    starts_latched_where_the_world_says(&make);
    follows_setpoints_within_velocity_limits(&make);
    reports_magnets_truthfully(&make);
    refuses_a_latch_outside_the_capture_envelope(&make);
    latches_inside_the_capture_envelope_after_settling(&make);
    holds_on_lost_commands(&make);
    rejects_bad_setpoints_without_moving(&make);
}

fn default_arm() -> ArmModel {
    ArmModel::preset("default").expect("the `default` arm preset exists")
}

fn default_world() -> World {
    World::preset("default").expect("the `default` world preset exists")
}

fn home(world: &World) -> JointVector {
    JointVector::from(world.home)
}

/// World pose of end 1 at the world's start, by forward kinematics from end 0
/// latched on the first base.
fn end1_start_pose(arm: &ArmModel, world: &World) -> Pose {
    let root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    root * Chain::new(arm, ArmEnd::End0).fk(&home(world))
}

/// A base at which `end`, with its frame at `end_pose`, is exactly latched;
/// then displaced by `shift` (m, along the frame's x) and tilted by `tilt`
/// (rad, about the frame's x).
fn base_at(end: ArmEnd, end_pose: &Pose, name: &str, shift: f64, tilt: f64) -> Base {
    let frame = end_pose * end.latch_offset().inverse();
    let x = frame.rotation * Vector3::x();
    let z = frame.rotation * Vector3::z();
    let tilted = UnitQuaternion::from_axis_angle(&Unit::new_normalize(x), tilt) * z;
    Base {
        name: name.to_string(),
        position: (frame.translation.vector + x * shift).into(),
        axis: Unit::new_normalize(tilted),
    }
}

fn configured<B: Backend>(make: &impl Fn() -> B, arm: ArmModel, world: World) -> B {
    let mut backend = make();
    backend
        .configure(BackendSetup::at_world_start(arm, world))
        .expect("configure with a valid setup succeeds");
    backend
        .activate(T0)
        .expect("activate after configure succeeds");
    backend
}

fn setpoint(seq: u64, q: &JointVector, magnets: [bool; 2]) -> Setpoint {
    let mut array = [0.0; JOINTS];
    array.copy_from_slice(q.as_slice());
    Setpoint::new(seq, seq, array, [0.0; JOINTS], [0.0; JOINTS], magnets)
}

/// Send `setpoint` every period from `from_ns` (inclusive) to `to_ns`
/// (exclusive), as the daemon would; returns the state read at `to_ns`.
fn send_repeatedly<B: Backend>(
    backend: &mut B,
    setpoint: &Setpoint,
    from_ns: u64,
    to_ns: u64,
) -> MeasuredState {
    let mut t = from_ns;
    let mut sp = *setpoint;
    while t < to_ns {
        let verdict = backend.write(&sp, t).expect("write while active succeeds");
        assert_eq!(
            verdict,
            SetpointVerdict::Applied,
            "a valid setpoint is applied (seq {})",
            sp.seq
        );
        backend.read(t).expect("read while active succeeds");
        sp.seq += 1;
        t += PERIOD;
    }
    backend.read(to_ns).expect("read while active succeeds")
}

fn max_joint_difference(a: &JointVector, b: &JointVector) -> f64 {
    (a - b).amax()
}

/// A joint target well inside the limits, `fraction` of the way from home
/// towards each joint's farther limit.
fn target_towards_far_limits(arm: &ArmModel, world: &World, fraction: f64) -> JointVector {
    let start = home(world);
    JointVector::from_fn(|i, _| {
        let limits = arm.limits[i];
        let far = if limits.max - start[i] >= start[i] - limits.min {
            limits.max
        } else {
            limits.min
        };
        start[i] + (far - start[i]) * fraction
    })
}

/// Lifecycle misuse is refused with the matching error.
pub fn enforces_the_lifecycle<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let world = default_world();
    let sp = setpoint(1, &home(&world), [true, false]);

    let mut backend = make();
    assert_eq!(
        backend.activate(T0),
        Err(BackendError::ActivateBeforeConfigure)
    );
    assert!(
        matches!(backend.read(T0), Err(BackendError::NotConfigured { .. })),
        "read before configure is refused"
    );
    assert!(
        matches!(
            backend.write(&sp, T0),
            Err(BackendError::NotConfigured { .. })
        ),
        "write before configure is refused"
    );
    assert!(matches!(
        backend.end_pose_in_world(ArmEnd::End1),
        Err(BackendError::NotConfigured { .. })
    ));

    backend
        .configure(BackendSetup::at_world_start(arm.clone(), world.clone()))
        .expect("configure succeeds");
    assert!(
        matches!(backend.write(&sp, T0), Err(BackendError::NotActive { .. })),
        "write before activate is refused"
    );
    assert!(
        matches!(backend.deactivate(), Err(BackendError::NotActive { .. })),
        "deactivate while inactive is refused"
    );
    backend
        .activate(T0)
        .expect("activate after configure succeeds");
    assert_eq!(backend.activate(T0), Err(BackendError::AlreadyActive));
    assert_eq!(
        backend.configure(BackendSetup::at_world_start(arm.clone(), world.clone())),
        Err(BackendError::ConfigureWhileActive)
    );
    assert_eq!(backend.write(&sp, T0 + MS), Ok(SetpointVerdict::Applied));
    assert_eq!(
        backend.read(T0),
        Err(BackendError::TimeWentBackwards {
            previous_ns: T0 + MS,
            now_ns: T0
        })
    );
    backend
        .deactivate()
        .expect("deactivate while active succeeds");
    assert!(
        matches!(
            backend.write(&sp, T0 + 2 * MS),
            Err(BackendError::NotActive { .. })
        ),
        "write after deactivate is refused"
    );
    backend
        .configure(BackendSetup::at_world_start(arm, world))
        .expect("a deactivated backend can be configured again");

    let mut empty = default_world();
    empty.bases.clear();
    let mut backend = make();
    assert!(matches!(
        backend.configure(BackendSetup::at_world_start(default_arm(), empty)),
        Err(BackendError::WorldWithoutBases { .. })
    ));
}

/// After configure, end 0 is latched on the first base at the world's start
/// pose, magnet on; end 1 is free, magnet off, where forward kinematics puts it.
pub fn starts_latched_where_the_world_says<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let world = default_world();
    let mut backend = configured(make, arm.clone(), world.clone());
    let state = backend.read(T0).expect("read succeeds");
    assert!(
        max_joint_difference(&state.q, &home(&world)) < JOINT_TOLERANCE,
        "joints start at home"
    );
    assert_eq!(
        state.end(ArmEnd::End0).latched_base,
        Some(0),
        "end 0 starts latched on the first base"
    );
    assert!(
        state.end(ArmEnd::End0).magnet_on,
        "end 0's magnet starts on"
    );
    assert_eq!(
        state.end(ArmEnd::End1).latched_base,
        None,
        "end 1 starts free"
    );
    assert!(
        !state.end(ArmEnd::End1).magnet_on,
        "end 1's magnet starts off"
    );
    assert!(!state.free_floating);

    let expected_root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    let root = backend
        .end_pose_in_world(ArmEnd::End0)
        .expect("pose query succeeds");
    assert!(
        (root.translation.vector - expected_root.translation.vector).norm() < 1e-9,
        "end 0 sits on the first base"
    );
    assert!(
        root.rotation.angle_to(&expected_root.rotation) < 1e-9,
        "end 0 has the start roll"
    );
    let expected_tip = end1_start_pose(&arm, &world);
    let tip = backend
        .end_pose_in_world(ArmEnd::End1)
        .expect("pose query succeeds");
    assert!(
        (tip.translation.vector - expected_tip.translation.vector).norm() < 1e-9,
        "end 1 is where FK puts it"
    );
    assert!(
        tip.rotation.angle_to(&expected_tip.rotation) < 1e-9,
        "end 1 is oriented as FK says"
    );
}

/// Joints reach a held setpoint, and never move faster than their limits.
pub fn follows_setpoints_within_velocity_limits<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let world = default_world();
    let mut backend = configured(make, arm.clone(), world.clone());
    let start = backend.read(T0).expect("read succeeds").q;
    let target = target_towards_far_limits(&arm, &world, 0.25);
    let sp = setpoint(1, &target, [true, false]);

    let after_10ms = send_repeatedly(&mut backend, &sp, T0, T0 + 10 * MS);
    let mut moved_any = false;
    for i in 0..JOINTS {
        let moved = (after_10ms.q[i] - start[i]).abs();
        let allowed = arm.limits[i].max_velocity * 0.010 + 1e-9;
        assert!(
            moved <= allowed,
            "joint {i} moved {moved} rad in 10 ms, its velocity limit allows {allowed}"
        );
        moved_any |= moved > 0.0;
        assert!(
            after_10ms.qd[i].abs() <= arm.limits[i].max_velocity * (1.0 + 1e-9),
            "joint {i} reports {} rad/s",
            after_10ms.qd[i]
        );
    }
    assert!(
        moved_any,
        "the joints follow a setpoint that differs from where they are"
    );

    let slowest = (0..JOINTS)
        .map(|i| (target[i] - start[i]).abs() / arm.limits[i].max_velocity)
        .fold(0.0, f64::max);
    let end = T0 + 10 * MS + ((slowest * 2.0 + 0.1) * 1e9) as u64;
    let reached = send_repeatedly(&mut backend, &sp, T0 + 10 * MS, end);
    assert!(
        max_joint_difference(&reached.q, &target) < JOINT_TOLERANCE,
        "joints reach a setpoint held long enough: off by {}",
        max_joint_difference(&reached.q, &target)
    );
    assert_eq!(
        reached.end(ArmEnd::End0).latched_base,
        Some(0),
        "the support stays latched while the arm moves"
    );
}

/// Magnet states follow the magnet commands.
pub fn reports_magnets_truthfully<B: Backend>(make: &impl Fn() -> B) {
    let world = default_world();
    let mut backend = configured(make, default_arm(), world.clone());
    let q = home(&world);
    let on = send_repeatedly(
        &mut backend,
        &setpoint(1, &q, [true, true]),
        T0,
        T0 + 5 * MS,
    );
    assert!(
        on.end(ArmEnd::End1).magnet_on,
        "end 1's magnet reports on once commanded on"
    );
    assert!(on.end(ArmEnd::End0).magnet_on, "end 0's magnet stays on");
    let off = send_repeatedly(
        &mut backend,
        &setpoint(10, &q, [true, false]),
        T0 + 5 * MS,
        T0 + 10 * MS,
    );
    assert!(
        !off.end(ArmEnd::End1).magnet_on,
        "end 1's magnet reports off once commanded off"
    );
    assert_eq!(
        off.end(ArmEnd::End1).latched_base,
        None,
        "end 1 latched nothing at home"
    );
    assert_eq!(
        off.end(ArmEnd::End0).latched_base,
        Some(0),
        "end 0 stays latched"
    );
}

/// With the magnet on just outside the envelope (displaced, or tilted), no
/// latch: the attempt is reported failed.
pub fn refuses_a_latch_outside_the_capture_envelope<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let template = default_world();
    let tip = end1_start_pose(&arm, &template);
    let envelope = template.envelope;
    let shift = (envelope.position_tolerance * 1.5).max(envelope.position_tolerance + 1e-3);
    let tilt = (envelope.angle_tolerance * 1.5).max(envelope.angle_tolerance + 1e-3);
    for (what, base) in [
        (
            "displaced",
            base_at(ArmEnd::End1, &tip, "just-outside", shift, 0.0),
        ),
        ("tilted", base_at(ArmEnd::End1, &tip, "tilted", 0.0, tilt)),
    ] {
        let mut world = template.clone();
        world.name = format!("conformance-{what}");
        world.bases.push(base);
        let mut backend = configured(make, arm.clone(), world.clone());
        let q = home(&world);
        let state = send_repeatedly(
            &mut backend,
            &setpoint(1, &q, [true, true]),
            T0,
            T0 + 500 * MS,
        );
        assert_eq!(
            state.end(ArmEnd::End1).latched_base,
            None,
            "no latch on a {what} base outside the envelope"
        );
        assert!(
            state.end(ArmEnd::End1).latch_failed,
            "a latch attempt on a {what} base is reported failed"
        );
        assert!(
            state.end(ArmEnd::End1).magnet_on,
            "the magnet is still reported on"
        );
        assert_eq!(
            state.end(ArmEnd::End0).latched_base,
            Some(0),
            "the support stays latched"
        );
    }
}

/// With the magnet on inside the envelope, the latch is confirmed after a
/// settle time, on that base, and not before.
pub fn latches_inside_the_capture_envelope_after_settling<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let mut world = default_world();
    let tip = end1_start_pose(&arm, &world);
    let inside = world.envelope.position_tolerance * 0.5;
    world.name = "conformance-inside".to_string();
    world
        .bases
        .push(base_at(ArmEnd::End1, &tip, "under-end-1", inside, 0.0));
    let new_base = world.bases.len() - 1;
    let mut backend = configured(make, arm, world.clone());
    let q = home(&world);
    let sp = setpoint(1, &q, [true, true]);
    assert_eq!(backend.write(&sp, T0), Ok(SetpointVerdict::Applied));
    let first = backend.read(T0).expect("read succeeds");
    assert_eq!(
        first.end(ArmEnd::End1).latched_base,
        None,
        "a latch is not confirmed the instant the magnet turns on"
    );

    let mut confirmed_at = None;
    let mut t = T0 + PERIOD;
    let mut next = sp;
    while t <= T0 + 500 * MS {
        next.seq += 1;
        backend.write(&next, t).expect("write succeeds");
        let state = backend.read(t).expect("read succeeds");
        if state.end(ArmEnd::End1).is_latched() {
            assert_eq!(
                state.end(ArmEnd::End1).latched_base,
                Some(new_base),
                "end 1 latches on the base it is over"
            );
            assert!(
                !state.end(ArmEnd::End1).latch_failed,
                "a confirmed latch is not reported failed"
            );
            confirmed_at = Some(t);
            break;
        }
        t += PERIOD;
    }
    assert!(
        confirmed_at.is_some(),
        "the latch is confirmed within 500 ms inside the envelope"
    );
    let state = backend.read(t + 100 * MS).expect("read succeeds");
    assert_eq!(
        state.end(ArmEnd::End0).latched_base,
        Some(0),
        "both ends are latched: double support"
    );
    assert_eq!(state.end(ArmEnd::End1).latched_base, Some(new_base));
}

/// Without setpoints the arm stops: two reads long after the last setpoint
/// agree, velocities are zero, and a far target was not reached.
pub fn holds_on_lost_commands<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let world = default_world();
    let mut backend = configured(make, arm.clone(), world.clone());
    let start = home(&world);
    // The joint whose far target takes longest to reach, at least 250 ms.
    let far = target_towards_far_limits(&arm, &world, 0.9);
    let (joint, duration) = (0..JOINTS)
        .map(|i| (i, (far[i] - start[i]).abs() / arm.limits[i].max_velocity))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("seven joints");
    assert!(
        duration >= 0.25,
        "precondition: some joint needs 250 ms to reach its far target (longest {duration} s)"
    );
    let mut target = start;
    target[joint] = far[joint];
    assert_eq!(
        backend.write(&setpoint(1, &target, [true, false]), T0),
        Ok(SetpointVerdict::Applied)
    );

    let later = backend.read(T0 + 2_000 * MS).expect("read succeeds");
    let much_later = backend.read(T0 + 4_000 * MS).expect("read succeeds");
    assert!(
        max_joint_difference(&later.q, &much_later.q) < JOINT_TOLERANCE,
        "joints do not move without setpoints"
    );
    assert!(
        much_later.qd.amax() < JOINT_TOLERANCE,
        "joint velocities are zero while holding"
    );
    let travelled = (much_later.q[joint] - start[joint]).abs();
    let asked = (target[joint] - start[joint]).abs();
    assert!(
        travelled < asked - 1e-3,
        "joint {joint} went on to the target of a lost link ({travelled} of {asked} rad)"
    );
    assert_eq!(
        much_later.end(ArmEnd::End0).latched_base,
        Some(0),
        "the support stays latched on a lost link"
    );
}

/// A setpoint with a wrong version, a NaN, or a position outside the limits
/// is refused with the matching verdict; the arm holds where it was and its
/// magnet commands are ignored.
pub fn rejects_bad_setpoints_without_moving<B: Backend>(make: &impl Fn() -> B) {
    let arm = default_arm();
    let world = default_world();
    let start = home(&world);
    let moving_target = target_towards_far_limits(&arm, &world, 0.5);
    let mut cases: Vec<(&str, Setpoint, SetpointVerdict)> = Vec::new();

    let mut nan_position = setpoint(2, &start, [false, false]);
    nan_position.q[3] = f64::NAN;
    cases.push((
        "a NaN position",
        nan_position,
        SetpointVerdict::RejectedNotFinite,
    ));
    let mut nan_velocity = setpoint(2, &start, [false, false]);
    nan_velocity.qd[0] = f64::NAN;
    cases.push((
        "a NaN velocity",
        nan_velocity,
        SetpointVerdict::RejectedNotFinite,
    ));
    let mut past_limit = setpoint(2, &start, [false, false]);
    past_limit.q[2] = arm.limits[2].max + 0.1;
    cases.push((
        "a position past its upper limit",
        past_limit,
        SetpointVerdict::RejectedOutsideLimits,
    ));
    let mut below_limit = setpoint(2, &start, [false, false]);
    below_limit.q[5] = arm.limits[5].min - 0.1;
    cases.push((
        "a position below its lower limit",
        below_limit,
        SetpointVerdict::RejectedOutsideLimits,
    ));
    let mut wrong_version = setpoint(2, &start, [false, false]);
    wrong_version.version = PROTOCOL_VERSION.wrapping_add(1);
    cases.push((
        "a wrong protocol version",
        wrong_version,
        SetpointVerdict::RejectedVersion,
    ));

    for (what, bad, expected) in cases {
        let mut backend = configured(make, arm.clone(), world.clone());
        let moving = send_repeatedly(
            &mut backend,
            &setpoint(1, &moving_target, [true, false]),
            T0,
            T0 + 20 * MS,
        );
        assert!(
            moving.qd.amax() > 0.0,
            "precondition: the arm is moving when the bad setpoint arrives"
        );
        let verdict = backend.write(&bad, T0 + 20 * MS).expect("write succeeds");
        assert_eq!(
            verdict, expected,
            "{what} is refused with the matching verdict"
        );
        let at_refusal = backend.read(T0 + 20 * MS).expect("read succeeds");
        let after = backend.read(T0 + 1_000 * MS).expect("read succeeds");
        assert!(
            max_joint_difference(&at_refusal.q, &after.q) < JOINT_TOLERANCE,
            "after {what} the arm holds (moved {} rad)",
            max_joint_difference(&at_refusal.q, &after.q)
        );
        assert_eq!(
            after.end(ArmEnd::End0).latched_base,
            Some(0),
            "after {what} the support stays latched"
        );
        assert!(
            after.end(ArmEnd::End0).magnet_on,
            "the magnet commands of {what} are ignored"
        );
    }
}
