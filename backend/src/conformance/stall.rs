//! A stalled backend process (SIGSTOP, a long page fault, a starved CPU):
//! mid-motion nothing reaches the backend for a while, then the stream goes
//! on where a daemon that kept its clock running would be, far ahead of the
//! arm. A backend must not apply that far reference in one burst: it resumes
//! from where the arm is, within the joints' velocity limits, and the
//! support latch holds throughout.
use super::{
    configured, default_arm, default_world, home, max_joint_difference, read_at, send_repeatedly,
    still, target_towards_far_limits, SmoothReference, Tolerances, PERIOD, T0,
};
use crate::backend::Backend;
use inchworm_kinematics::{ArmEnd, JOINTS};
use inchworm_protocol::SetpointVerdict;

const MS: u64 = 1_000_000;

/// The stalls every backend is put through (ms).
pub const STALLS_MS: [u64; 3] = [300, 1_000, 2_000];

/// For each of [`STALLS_MS`]: a third into a long smooth reference nothing
/// arrives for the stall, then the reference goes on from where it would
/// be; the arm never exceeds its velocity limits, the support stays latched
/// with no fault, and the arm ends at the reference's end.
pub fn resumes_within_limits_after_a_stall<B: Backend>(
    make: &impl Fn() -> B,
    tolerances: &Tolerances,
) {
    for stall_ms in STALLS_MS {
        resumes_after(make, tolerances, stall_ms * MS);
    }
}

fn resumes_after<B: Backend>(make: &impl Fn() -> B, tolerances: &Tolerances, stall_ns: u64) {
    let arm = default_arm();
    let world = default_world();
    let mut driver = configured(make, arm.clone(), world.clone());
    let start = home(&world);
    let target = target_towards_far_limits(&arm, &world, 0.5);
    let reference = SmoothReference::new(&arm, start, target);
    let cut = reference.duration_ns() / 3;
    assert!(
        reference.duration_ns() > cut + 300 * MS,
        "precondition: the reference goes on after the stall"
    );
    reference.stream(&mut driver, &arm, [true, false], T0, cut);
    let before = read_at(&mut driver, T0 + cut);
    assert!(
        before.qd.amax() > 0.1,
        "precondition: the arm moves when the backend stalls"
    );
    let (ahead, _) = reference.at(cut + stall_ns);
    let stall_s = stall_ns as f64 * 1e-9;
    assert!(
        max_joint_difference(&ahead, &before.q) > 0.2 * stall_s.min(1.0),
        "precondition: the reference after the stall is far from the arm"
    );

    let mut t = cut + stall_ns;
    let mut fastest: f64 = 0.0;
    while t < reference.duration_ns() {
        let (q, qd) = reference.at(t);
        let sp = super::setpoint(1 + t / PERIOD, &q, &qd, [true, false]);
        let verdict = driver
            .apply(&sp, T0 + t)
            .expect("write while active succeeds");
        assert_eq!(verdict, SetpointVerdict::Applied);
        let state = driver.read();
        for j in 0..JOINTS {
            fastest = fastest.max(state.qd[j].abs() / arm.limits[j].max_velocity);
        }
        assert_eq!(
            state.end(ArmEnd::End0).latched_base,
            Some(0),
            "after a {stall_s} s stall the support stays latched (at {} ms of the reference; {:?})",
            t / MS,
            state.fault
        );
        assert_eq!(
            state.fault, None,
            "after a {stall_s} s stall, catching up is no fault"
        );
        t += PERIOD;
    }
    assert!(
        fastest <= 1.0 + tolerances.velocity_slack,
        "after a {stall_s} s stall the joints keep within their velocity limits: {fastest} of the limit"
    );
    // The arm catches up with the still end of the reference.
    let end = T0 + reference.duration_ns();
    let catch_up = 3_000 * MS + tolerances.settle_ns;
    let settled = send_repeatedly(
        &mut driver,
        &still(2_000_000, &target, [true, false]),
        end,
        end + catch_up,
    );
    assert!(
        max_joint_difference(&settled.q, &target) <= tolerances.final_rad,
        "after a {stall_s} s stall the arm reaches the reference's end: off by {} rad",
        max_joint_difference(&settled.q, &target)
    );
    assert_eq!(settled.end(ArmEnd::End0).latched_base, Some(0));
    assert_eq!(settled.fault, None);
}
