//! The conformance suite every [`Backend`] must pass, written once and
//! generic over the backend, with per-backend [`Tolerances`]: an ideal
//! backend reaches setpoints exactly, a tracking backend within a stated
//! error and settle time. Instantiate it with one line in a test file:
//!
//! ```ignore
//! inchworm_backend::conformance_suite!(kinematic, KinematicBackend::new, Tolerances::IDEAL, simulator);
//! ```
//!
//! Each check is a public function taking a factory of *unconfigured*
//! backends; a failed check panics saying what the backend did wrong. Every
//! backend is driven through the [`Driver`], as the runner drives it.
//!
//! The suite uses the built-in `default` arm and world. Where it needs a base
//! at a particular place (to latch on, or just outside the envelope), it adds
//! one to a copy of the world, placed from the forward kinematics of the
//! world's start pose, computed here, independently of the backend.
//!
//! References are smooth (a half-cosine from start to goal at 80% of the
//! velocity and acceleration limits), as the daemon's are: a tracking
//! backend has no velocity cap of its own and follows the stream.
//!
//! Expectations on timing, so that any reasonable backend fits: the latch
//! settle time is above zero and below 500 ms; the command watchdog holds the
//! arm within 250 ms of the last setpoint.
use crate::backend::{Backend, ConfiguredBackend, SimulatorQueries};
use crate::driver::{ActiveDriver, Driver};
use crate::error::{BackendError, TimeWentBackwards};
use crate::setup::BackendSetup;
use crate::state::MeasuredState;
use inchworm_kinematics::{ArmEnd, ArmModel, Base, Chain, JointVector, Pose, World, JOINTS};
use inchworm_protocol::{Setpoint, SetpointVerdict, PROTOCOL_VERSION};
use nalgebra::{Unit, UnitQuaternion, Vector3};
use std::f64::consts::PI;

pub mod stall;

const MS: u64 = 1_000_000;
/// Time of activation in every check (any non-zero origin will do).
const T0: u64 = 1_000 * MS;
/// The daemon's nominal period.
const PERIOD: u64 = MS;

/// How closely a backend must do what it is told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Largest joint error from a smooth reference while following it (rad).
    pub tracking_rad: f64,
    /// Largest joint error once the reference has stood still for
    /// [`Tolerances::settle_ns`], and at the start (rad).
    pub final_rad: f64,
    /// Time after the reference stops within which the error is below
    /// [`Tolerances::final_rad`] (ns).
    pub settle_ns: u64,
    /// Allowed excess over a joint's velocity limit, as a fraction.
    pub velocity_slack: f64,
    /// Largest joint drift while holding, between two reads 1 s apart (rad).
    pub still_rad: f64,
    /// Largest joint speed while holding (rad/s).
    pub still_rad_per_s: f64,
}

impl Tolerances {
    /// An ideal backend: setpoints are reached exactly, holding is exact.
    pub const IDEAL: Tolerances = Tolerances {
        tracking_rad: 1e-9,
        final_rad: 1e-9,
        settle_ns: 0,
        velocity_slack: 1e-9,
        still_rad: 1e-9,
        still_rad_per_s: 1e-9,
    };
}

/// Run every check that needs no ground truth on backends made by `make`.
pub fn run_all<B: Backend>(make: impl Fn() -> B, tolerances: &Tolerances) {
    enforces_the_lifecycle(&make, tolerances);
    starts_latched_where_the_setup_says(&make, tolerances);
    tracks_a_smooth_reference(&make, tolerances);
    reports_magnets_truthfully(&make, tolerances);
    refuses_a_latch_outside_the_capture_envelope(&make, tolerances);
    latches_inside_the_capture_envelope_after_settling(&make, tolerances);
    holds_on_lost_commands(&make, tolerances);
    rejects_bad_setpoints_and_holds(&make, tolerances);
    stall::resumes_within_limits_after_a_stall(&make, tolerances);
    brakes_hold_until_released_and_reset(&make, tolerances);
}

/// Instantiate the suite for one backend: a module `$name` of `#[test]`s,
/// one per check. `$make` builds an unconfigured backend; `$tolerances` is a
/// [`Tolerances`]. Add `simulator` for a backend that also implements
/// [`SimulatorQueries`], to check its ground truth too.
#[macro_export]
macro_rules! conformance_suite {
    ($name:ident, $make:expr, $tolerances:expr) => {
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            $crate::conformance_suite!(@checks $make, $tolerances);
        }
    };
    ($name:ident, $make:expr, $tolerances:expr, simulator) => {
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            $crate::conformance_suite!(@checks $make, $tolerances);
            #[test]
            fn ends_are_where_forward_kinematics_puts_them() {
                $crate::conformance::ends_are_where_forward_kinematics_puts_them(&$make, &$tolerances);
            }
        }
    };
    (@checks $make:expr, $tolerances:expr) => {
        #[test]
        fn enforces_the_lifecycle() {
            $crate::conformance::enforces_the_lifecycle(&$make, &$tolerances);
        }
        #[test]
        fn starts_latched_where_the_setup_says() {
            $crate::conformance::starts_latched_where_the_setup_says(&$make, &$tolerances);
        }
        #[test]
        fn tracks_a_smooth_reference() {
            $crate::conformance::tracks_a_smooth_reference(&$make, &$tolerances);
        }
        #[test]
        fn reports_magnets_truthfully() {
            $crate::conformance::reports_magnets_truthfully(&$make, &$tolerances);
        }
        #[test]
        fn refuses_a_latch_outside_the_capture_envelope() {
            $crate::conformance::refuses_a_latch_outside_the_capture_envelope(&$make, &$tolerances);
        }
        #[test]
        fn latches_inside_the_capture_envelope_after_settling() {
            $crate::conformance::latches_inside_the_capture_envelope_after_settling(&$make, &$tolerances);
        }
        #[test]
        fn holds_on_lost_commands() {
            $crate::conformance::holds_on_lost_commands(&$make, &$tolerances);
        }
        #[test]
        fn rejects_bad_setpoints_and_holds() {
            $crate::conformance::rejects_bad_setpoints_and_holds(&$make, &$tolerances);
        }
        #[test]
        fn resumes_within_limits_after_a_stall() {
            $crate::conformance::stall::resumes_within_limits_after_a_stall(&$make, &$tolerances);
        }
        #[test]
        fn brakes_hold_until_released_and_reset() {
            $crate::conformance::brakes_hold_until_released_and_reset(&$make, &$tolerances);
        }
    };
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

/// The incarnation the suite's backends run as.
const INCARNATION: u64 = 0x1c0f_fee0;

fn configured<B: Backend>(
    make: &impl Fn() -> B,
    arm: ArmModel,
    world: World,
) -> ActiveDriver<B::Configured> {
    let mut driver = Driver::new(make());
    driver.set_incarnation(INCARNATION);
    driver
        .configure(BackendSetup::at_world_start(arm, world))
        .expect("configure with a valid setup succeeds")
        .activate(T0)
        .expect("activate after configure succeeds")
}

fn setpoint(seq: u64, q: &JointVector, qd: &JointVector, magnets: [bool; 2]) -> Setpoint {
    Setpoint::new(seq, seq, (*q).into(), (*qd).into(), [0.0; JOINTS], magnets)
}

fn still(seq: u64, q: &JointVector, magnets: [bool; 2]) -> Setpoint {
    setpoint(seq, q, &JointVector::zeros(), magnets)
}

/// Send `setpoint` every period from `from_ns` (inclusive) to `to_ns`
/// (exclusive), as the daemon would; returns the state at `to_ns`.
fn send_repeatedly<C: ConfiguredBackend>(
    driver: &mut ActiveDriver<C>,
    setpoint: &Setpoint,
    from_ns: u64,
    to_ns: u64,
) -> MeasuredState {
    let mut t = from_ns;
    let mut sp = *setpoint;
    while t < to_ns {
        let verdict = driver.apply(&sp, t).expect("write while active succeeds");
        assert_eq!(
            verdict,
            SetpointVerdict::Applied,
            "a valid setpoint is applied (seq {})",
            sp.seq
        );
        sp.seq += 1;
        t += PERIOD;
    }
    read_at(driver, to_ns)
}

/// Sends the still setpoint `q` with `magnets` every millisecond over
/// `[from_ns, to_ns)`, each one applied; the state at `to_ns`. For a
/// backend's own tests beyond the suite.
pub fn hold_still<C: ConfiguredBackend>(
    driver: &mut ActiveDriver<C>,
    q: &JointVector,
    magnets: [bool; 2],
    from_ns: u64,
    to_ns: u64,
) -> MeasuredState {
    send_repeatedly(driver, &still(from_ns / PERIOD, q, magnets), from_ns, to_ns)
}

/// Advances to `t` and reads the measured state.
pub fn read_at<C: ConfiguredBackend>(driver: &mut ActiveDriver<C>, t: u64) -> MeasuredState {
    driver.advance_to(t).expect("advance succeeds");
    driver.read()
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

/// A half-cosine from `from` to `to` whose peak velocity and acceleration
/// are at most 80% of every joint's limits.
struct SmoothReference {
    from: JointVector,
    to: JointVector,
    duration_s: f64,
}

impl SmoothReference {
    fn new(arm: &ArmModel, from: JointVector, to: JointVector) -> SmoothReference {
        // q = from + d (1 - cos(pi t / T)) / 2: peak qd = d pi / (2T),
        // peak qdd = d pi^2 / (2 T^2).
        let duration_s = (0..JOINTS)
            .map(|i| {
                let d = (to[i] - from[i]).abs();
                let l = arm.limits[i];
                let by_velocity = d * PI / (2.0 * 0.8 * l.max_velocity);
                let by_acceleration = (d * PI * PI / (2.0 * 0.8 * l.max_acceleration)).sqrt();
                by_velocity.max(by_acceleration)
            })
            .fold(0.0, f64::max);
        SmoothReference {
            from,
            to,
            duration_s,
        }
    }

    fn duration_ns(&self) -> u64 {
        (self.duration_s * 1e9).ceil() as u64
    }

    /// Position and velocity `t_ns` after the start.
    fn at(&self, t_ns: u64) -> (JointVector, JointVector) {
        let t = (t_ns as f64 * 1e-9).min(self.duration_s);
        let phase = PI * t / self.duration_s;
        let d = self.to - self.from;
        let q = self.from + d * ((1.0 - phase.cos()) / 2.0);
        let qd = d * (PI / (2.0 * self.duration_s) * phase.sin());
        (q, qd)
    }

    /// Stream the reference from `start_ns` for `for_ns` (or to its end);
    /// returns the largest joint error seen against the reference and the
    /// largest joint speed as a fraction of its limit.
    fn stream<C: ConfiguredBackend>(
        &self,
        driver: &mut ActiveDriver<C>,
        arm: &ArmModel,
        magnets: [bool; 2],
        start_ns: u64,
        for_ns: u64,
    ) -> (f64, f64) {
        let mut worst_error: f64 = 0.0;
        let mut worst_speed: f64 = 0.0;
        let mut previous: Option<JointVector> = None;
        let mut t = 0;
        while t < for_ns.min(self.duration_ns()) {
            let (q, qd) = self.at(t);
            let verdict = driver
                .apply(&setpoint(1 + t / PERIOD, &q, &qd, magnets), start_ns + t)
                .expect("write while active succeeds");
            assert_eq!(
                verdict,
                SetpointVerdict::Applied,
                "a smooth reference is applied"
            );
            // The state at `t` answers the reference written one period
            // before (the one just written has not acted yet).
            let state = driver.read();
            if let Some(followed) = previous {
                worst_error = worst_error.max(max_joint_difference(&state.q, &followed));
            }
            previous = Some(q);
            for i in 0..JOINTS {
                worst_speed = worst_speed.max(state.qd[i].abs() / arm.limits[i].max_velocity);
            }
            t += PERIOD;
        }
        (worst_error, worst_speed)
    }
}

/// The lifecycle's transitions work and time is policed. (Calls in the
/// wrong order do not compile: see [`crate::driver`].) A configured, not yet
/// active backend can be advanced and read and stands still; activated,
/// deactivated and activated again, it follows setpoints; time handed in
/// never goes back; a world without bases is refused at configure.
pub fn enforces_the_lifecycle<B: Backend>(make: &impl Fn() -> B, tolerances: &Tolerances) {
    let arm = default_arm();
    let world = default_world();
    let start = home(&world);
    let sp = still(1, &start, [true, false]);

    let mut configured = Driver::new(make())
        .configure(BackendSetup::at_world_start(arm.clone(), world.clone()))
        .expect("configure succeeds");
    configured
        .advance_to(T0 - 10 * MS)
        .expect("a configured backend advances");
    let before = configured.read();
    assert!(
        max_joint_difference(&before.q, &start) <= tolerances.final_rad,
        "configured, the joints are at the setup's start"
    );
    assert!(
        matches!(
            configured.advance_to(T0 - 11 * MS),
            Err(TimeWentBackwards { previous_ns, now_ns }) if previous_ns == T0 - 10 * MS && now_ns == T0 - 11 * MS
        ),
        "an inactive backend refuses time that goes back"
    );
    let mut driver = configured
        .activate(T0)
        .expect("activate after configure succeeds");
    assert_eq!(
        driver.apply(&sp, T0 + MS).ok(),
        Some(SetpointVerdict::Applied)
    );
    assert!(matches!(
        driver.advance_to(T0),
        Err(TimeWentBackwards {
            previous_ns,
            now_ns
        }) if previous_ns == T0 + MS && now_ns == T0
    ));
    assert!(
        matches!(driver.apply(&sp, T0), Err(TimeWentBackwards { .. })),
        "a setpoint at an earlier time is refused"
    );
    let mut configured = driver.deactivate();
    configured
        .advance_to(T0 + 2 * MS)
        .expect("a deactivated backend advances");
    assert!(
        matches!(
            configured.activate(T0 + MS),
            Err(BackendError::TimeWentBackwards(TimeWentBackwards { .. }))
        ),
        "activating at an earlier time is refused"
    );
    let mut driver = Driver::new(make())
        .configure(BackendSetup::at_world_start(arm.clone(), world.clone()))
        .expect("configure succeeds")
        .activate(T0)
        .expect("activate succeeds")
        .deactivate()
        .activate(T0 + MS)
        .expect("a deactivated backend activates again");
    assert_eq!(
        driver.apply(&sp, T0 + 2 * MS).ok(),
        Some(SetpointVerdict::Applied),
        "activated again, it follows setpoints"
    );

    let mut empty = default_world();
    empty.bases.clear();
    assert!(matches!(
        Driver::new(make()).configure(BackendSetup::at_world_start(default_arm(), empty)),
        Err(BackendError::WorldWithoutBases { .. })
    ));
}

/// After configure, end 0 is latched on the first base, magnet on; end 1 is
/// free, magnet off; joints at home; no fault; finite efforts.
pub fn starts_latched_where_the_setup_says<B: Backend>(
    make: &impl Fn() -> B,
    tolerances: &Tolerances,
) {
    let world = default_world();
    let mut driver = configured(make, default_arm(), world.clone());
    let state = read_at(&mut driver, T0 + 100 * MS);
    assert!(
        max_joint_difference(&state.q, &home(&world)) <= tolerances.final_rad,
        "joints start at home (off by {})",
        max_joint_difference(&state.q, &home(&world))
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
    assert_eq!(state.fault, None, "no fault at the start");
    assert!(
        state.effort.iter().all(|e| e.is_finite()),
        "efforts are finite"
    );
}

/// A smooth reference is followed within the tracking tolerance, never
/// faster than the velocity limits (with the slack), and its end is reached
/// within the settle time.
pub fn tracks_a_smooth_reference<B: Backend>(make: &impl Fn() -> B, tolerances: &Tolerances) {
    let arm = default_arm();
    let world = default_world();
    let mut driver = configured(make, arm.clone(), world.clone());
    let start = home(&world);
    let target = target_towards_far_limits(&arm, &world, 0.25);
    let reference = SmoothReference::new(&arm, start, target);
    let (error, speed) = reference.stream(&mut driver, &arm, [true, false], T0, u64::MAX);
    assert!(
        error <= tolerances.tracking_rad,
        "joints follow a smooth reference within {} rad: off by {error} rad",
        tolerances.tracking_rad
    );
    assert!(
        speed <= 1.0 + tolerances.velocity_slack,
        "joints stay within their velocity limits: {speed} of the limit"
    );
    let end = T0 + reference.duration_ns();
    let settled = send_repeatedly(
        &mut driver,
        &still(1_000_000, &target, [true, false]),
        end,
        end + tolerances.settle_ns.max(PERIOD),
    );
    assert!(
        max_joint_difference(&settled.q, &target) <= tolerances.final_rad,
        "joints reach the end of the reference within the settle time: off by {}",
        max_joint_difference(&settled.q, &target)
    );
    assert_eq!(
        settled.end(ArmEnd::End0).latched_base,
        Some(0),
        "the support stays latched while the arm moves"
    );
    assert_eq!(
        settled.fault, None,
        "following a feasible reference is no fault"
    );
}

/// Magnet states follow the magnet commands.
pub fn reports_magnets_truthfully<B: Backend>(make: &impl Fn() -> B, _tolerances: &Tolerances) {
    let world = default_world();
    let mut driver = configured(make, default_arm(), world.clone());
    let q = home(&world);
    let on = send_repeatedly(&mut driver, &still(1, &q, [true, true]), T0, T0 + 5 * MS);
    assert!(
        on.end(ArmEnd::End1).magnet_on,
        "end 1's magnet reports on once commanded on"
    );
    assert!(on.end(ArmEnd::End0).magnet_on, "end 0's magnet stays on");
    let off = send_repeatedly(
        &mut driver,
        &still(10, &q, [true, false]),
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
pub fn refuses_a_latch_outside_the_capture_envelope<B: Backend>(
    make: &impl Fn() -> B,
    _tolerances: &Tolerances,
) {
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
        let mut driver = configured(make, arm.clone(), world.clone());
        let q = home(&world);
        let state = send_repeatedly(&mut driver, &still(1, &q, [true, true]), T0, T0 + 500 * MS);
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
pub fn latches_inside_the_capture_envelope_after_settling<B: Backend>(
    make: &impl Fn() -> B,
    _tolerances: &Tolerances,
) {
    let arm = default_arm();
    let mut world = default_world();
    let tip = end1_start_pose(&arm, &world);
    let inside = world.envelope.position_tolerance * 0.5;
    world.name = "conformance-inside".to_string();
    world
        .bases
        .push(base_at(ArmEnd::End1, &tip, "under-end-1", inside, 0.0));
    let new_base = world.bases.len() - 1;
    let mut driver = configured(make, arm, world.clone());
    let q = home(&world);
    let sp = still(1, &q, [true, true]);
    assert_eq!(driver.apply(&sp, T0).ok(), Some(SetpointVerdict::Applied));
    let first = driver.read();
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
        driver.apply(&next, t).expect("write succeeds");
        let state = driver.read();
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
    let state = send_repeatedly(&mut driver, &next, t + PERIOD, t + 100 * MS);
    assert_eq!(
        state.end(ArmEnd::End0).latched_base,
        Some(0),
        "both ends are latched: double support"
    );
    assert_eq!(state.end(ArmEnd::End1).latched_base, Some(new_base));
    assert_eq!(state.fault, None, "double support at rest is no fault");
}

/// Without setpoints the arm stops: two reads long after the last setpoint
/// agree, velocities are near zero, and the far goal was not reached.
pub fn holds_on_lost_commands<B: Backend>(make: &impl Fn() -> B, tolerances: &Tolerances) {
    let arm = default_arm();
    let world = default_world();
    let mut driver = configured(make, arm.clone(), world.clone());
    let start = home(&world);
    let far = target_towards_far_limits(&arm, &world, 0.5);
    let reference = SmoothReference::new(&arm, start, far);
    assert!(
        reference.duration_ns() >= 1_000 * MS,
        "precondition: the reference lasts over a second"
    );
    // Follow a third of it, then the link goes quiet.
    let cut = reference.duration_ns() / 3;
    reference.stream(&mut driver, &arm, [true, false], T0, cut);
    let later = read_at(&mut driver, T0 + cut + 2_000 * MS);
    let much_later = read_at(&mut driver, T0 + cut + 3_000 * MS);
    assert!(
        max_joint_difference(&later.q, &much_later.q) <= tolerances.still_rad,
        "joints do not move without setpoints (moved {} rad in 1 s)",
        max_joint_difference(&later.q, &much_later.q)
    );
    assert!(
        much_later.qd.amax() <= tolerances.still_rad_per_s,
        "joint velocities are near zero while holding: {} rad/s",
        much_later.qd.amax()
    );
    let travelled = max_joint_difference(&much_later.q, &start);
    let asked = max_joint_difference(&far, &start);
    assert!(
        travelled < asked * 0.75,
        "the arm went on towards the goal of a lost link ({travelled} of {asked} rad)"
    );
    assert_eq!(
        much_later.end(ArmEnd::End0).latched_base,
        Some(0),
        "the support stays latched on a lost link"
    );
}

/// A setpoint with a wrong version, a NaN, a malformed magnet flag or a
/// position outside the limits is refused with the matching verdict; the arm
/// holds near where it was and the refused magnet commands are ignored.
pub fn rejects_bad_setpoints_and_holds<B: Backend>(make: &impl Fn() -> B, tolerances: &Tolerances) {
    let arm = default_arm();
    let world = default_world();
    let start = home(&world);
    let moving_target = target_towards_far_limits(&arm, &world, 0.5);
    let mut cases: Vec<(&str, Setpoint, SetpointVerdict)> = Vec::new();

    let mut nan_position = still(2, &start, [false, false]);
    nan_position.q[3] = f64::NAN;
    cases.push((
        "a NaN position",
        nan_position,
        SetpointVerdict::RejectedNotFinite,
    ));
    let mut nan_velocity = still(2, &start, [false, false]);
    nan_velocity.qd[0] = f64::NAN;
    cases.push((
        "a NaN velocity",
        nan_velocity,
        SetpointVerdict::RejectedNotFinite,
    ));
    let mut past_limit = still(2, &start, [false, false]);
    past_limit.q[2] = arm.limits[2].max + 0.1;
    cases.push((
        "a position past its upper limit",
        past_limit,
        SetpointVerdict::RejectedOutsideLimits,
    ));
    let mut below_limit = still(2, &start, [false, false]);
    below_limit.q[5] = arm.limits[5].min - 0.1;
    cases.push((
        "a position below its lower limit",
        below_limit,
        SetpointVerdict::RejectedOutsideLimits,
    ));
    let mut wrong_version = still(2, &start, [false, false]);
    wrong_version.version = PROTOCOL_VERSION.wrapping_add(1);
    cases.push((
        "a wrong protocol version",
        wrong_version,
        SetpointVerdict::RejectedVersion,
    ));
    let mut magnet_seven = still(2, &start, [false, false]);
    magnet_seven.magnet_on[0] = 7;
    cases.push((
        "a magnet byte of 7",
        magnet_seven,
        SetpointVerdict::RejectedMalformed,
    ));
    // What a daemon still sends right after this backend replaced another: planned for
    // the arm the earlier backend reported, moving towards the far limits.
    let mut stale = still(2, &moving_target, [false, false]);
    stale.backend_incarnation = INCARNATION + 1;
    cases.push((
        "a setpoint meant for another backend incarnation",
        stale,
        SetpointVerdict::RejectedStale,
    ));

    let reference = SmoothReference::new(&arm, start, moving_target);
    let moving_for = reference.duration_ns() / 3;
    for (what, bad, expected) in cases {
        let mut driver = configured(make, arm.clone(), world.clone());
        reference.stream(&mut driver, &arm, [true, false], T0, moving_for);
        let moving = driver.read();
        assert!(
            moving.qd.amax() > 0.0,
            "precondition: the arm is moving when the bad setpoint arrives"
        );
        let at = T0 + moving_for;
        let verdict = driver.apply(&bad, at).expect("write succeeds");
        assert_eq!(
            verdict, expected,
            "{what} is refused with the matching verdict"
        );
        let at_refusal = driver.read();
        let settled = read_at(&mut driver, at + tolerances.settle_ns.max(PERIOD));
        let after = read_at(&mut driver, at + tolerances.settle_ns + 1_000 * MS);
        assert!(
            max_joint_difference(&at_refusal.q, &settled.q) <= tolerances.tracking_rad,
            "after {what} the arm stops near where it was (moved {} rad)",
            max_joint_difference(&at_refusal.q, &settled.q)
        );
        assert!(
            max_joint_difference(&settled.q, &after.q) <= tolerances.still_rad,
            "after {what} the arm holds (moved {} rad in 1 s)",
            max_joint_difference(&settled.q, &after.q)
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

/// Ground truth of a simulator: end 0 sits on the first base with the start
/// roll, end 1 is where forward kinematics puts it, the arm does not float.
pub fn ends_are_where_forward_kinematics_puts_them<B>(
    make: &impl Fn() -> B,
    tolerances: &Tolerances,
) where
    B: Backend,
    B::Configured: SimulatorQueries,
{
    let arm = default_arm();
    let world = default_world();
    let mut driver = configured(make, arm.clone(), world.clone());
    let check = |driver: &mut ActiveDriver<B::Configured>, q: &JointVector, when: &str| {
        let sim = driver.backend();
        assert!(!sim.free_floating(), "{when}: the arm does not float");
        let expected_root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
        let root = sim.end_pose_in_world(ArmEnd::End0);
        let position_tolerance = 1e-9 + tolerances.final_rad;
        assert!(
            (root.translation.vector - expected_root.translation.vector).norm()
                <= position_tolerance,
            "{when}: end 0 sits on the first base"
        );
        assert!(
            root.rotation.angle_to(&expected_root.rotation) <= position_tolerance,
            "{when}: end 0 has the start roll"
        );
        let measured = driver.read().q;
        let expected_tip = expected_root * Chain::new(&arm, ArmEnd::End0).fk(&measured);
        let tip = driver.backend().end_pose_in_world(ArmEnd::End1);
        // A tracking model's links flex a little at the joints: allow the
        // final joint tolerance over the arm's length.
        let lever = 1e-9 + tolerances.final_rad * 1.5;
        assert!(
            (tip.translation.vector - expected_tip.translation.vector).norm() <= lever,
            "{when}: end 1 is where FK of the measured joints puts it (off by {} m)",
            (tip.translation.vector - expected_tip.translation.vector).norm()
        );
        assert!(
            tip.rotation.angle_to(&expected_tip.rotation) <= lever * 5.0,
            "{when}: end 1 is oriented as FK says"
        );
        assert!(
            max_joint_difference(&measured, q) <= tolerances.tracking_rad.max(tolerances.final_rad),
            "{when}: joints near the reference"
        );
    };
    driver.advance_to(T0 + 10 * MS).expect("advance");
    check(&mut driver, &home(&world), "at the start");
    let target = target_towards_far_limits(&arm, &world, 0.2);
    let reference = SmoothReference::new(&arm, home(&world), target);
    reference.stream(&mut driver, &arm, [true, false], T0 + 10 * MS, u64::MAX);
    let end = T0 + 10 * MS + reference.duration_ns();
    send_repeatedly(
        &mut driver,
        &still(1_000_000, &target, [true, false]),
        end,
        end + tolerances.settle_ns.max(PERIOD),
    );
    check(&mut driver, &target, "after a motion");
}

/// The daemon's emergency stop at the boundary: setpoints with the brake command
/// engage the brakes (reported in the measured state), and the joints then hold where
/// they are whatever the joint reference says, the support still latched; the brake
/// command off together with a reset request (as the daemon sends them after
/// `armctl reset`) releases them, and the arm follows setpoints again.
pub fn brakes_hold_until_released_and_reset<B: Backend>(
    make: &impl Fn() -> B,
    tolerances: &Tolerances,
) {
    let arm = default_arm();
    let world = default_world();
    let mut driver = configured(make, arm.clone(), world.clone());
    let start = home(&world);
    let far = target_towards_far_limits(&arm, &world, 0.2);
    let send = |driver: &mut ActiveDriver<B::Configured>,
                q: &JointVector,
                brakes: bool,
                reset: u16,
                from: u64,
                to: u64| {
        let mut t = from;
        while t < to {
            let mut sp = still(t / PERIOD, q, [true, false]);
            sp.brakes = brakes as u8;
            sp.reset_seq = reset;
            sp.daemon_incarnation = 0xB4A;
            let verdict = driver.apply(&sp, t).expect("write while active succeeds");
            assert_eq!(
                verdict,
                SetpointVerdict::Applied,
                "a brake command is applied"
            );
            t += PERIOD;
        }
        read_at(driver, to)
    };
    let engaged = send(&mut driver, &start, true, 0, T0, T0 + 100 * MS);
    assert!(engaged.brakes_engaged, "the brakes are reported engaged");
    let held = send(&mut driver, &far, true, 0, T0 + 100 * MS, T0 + 600 * MS);
    let moved = max_joint_difference(&held.q, &engaged.q);
    assert!(
        moved <= tolerances.still_rad.max(1e-3),
        "braked, the joints hold whatever the reference (moved {moved} rad towards it)"
    );
    assert!(held.brakes_engaged);
    assert_eq!(
        held.end(ArmEnd::End0).latched_base,
        Some(0),
        "the support holds"
    );
    let here = held.q;
    let released = send(&mut driver, &here, false, 1, T0 + 600 * MS, T0 + 700 * MS);
    assert!(
        !released.brakes_engaged,
        "released by the brake command and a reset"
    );
    let after = send(&mut driver, &far, false, 1, T0 + 700 * MS, T0 + 1_700 * MS);
    let travelled = max_joint_difference(&after.q, &here);
    assert!(
        travelled > 0.1 * max_joint_difference(&far, &here),
        "released, the arm follows again (moved {travelled} rad)"
    );
}
