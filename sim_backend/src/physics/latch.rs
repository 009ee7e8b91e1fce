//! The latch: an energised magnet that has settled inside a capture envelope
//! welds its end to the ground where the end is (a fixed impulse joint, no
//! snap); it holds until the magnet is released or the constraint force or
//! torque exceeds the holding limits, when it breaks.
use super::convert::to_rapier;
use super::model::RapierArm;
use inchworm_kinematics::{ArmEnd, Pose};
use rapier3d_f64::prelude::*;

/// Weld `end` at its current world pose.
pub fn weld(rapier: &mut RapierArm, end: ArmEnd) -> ImpulseJointHandle {
    let pose: Pose = rapier.end_pose(end);
    let joint = FixedJointBuilder::new()
        .local_frame1(to_rapier(&pose))
        .local_frame2(rapier3d_f64::math::Pose::IDENTITY)
        .build();
    let body = rapier.end_body(end);
    rapier.joints.insert(rapier.ground, body, joint, true)
}

/// Remove a weld.
pub fn release(rapier: &mut RapierArm, handle: ImpulseJointHandle) {
    rapier.joints.remove(handle, true);
}

/// The force (N) and torque (N m) a weld applied in the last step. Rapier
/// splits a step into `num_solver_iterations` substeps and keeps the
/// impulses of the last one, so they are divided by the substep's length.
pub fn load(rapier: &RapierArm, handle: ImpulseJointHandle) -> (f64, f64) {
    let Some(joint) = rapier.joints.get(handle) else {
        return (0.0, 0.0);
    };
    let dt = rapier.parameters.dt / rapier.parameters.num_solver_iterations.max(1) as f64;
    let i = joint.impulses;
    let force = (i[0] * i[0] + i[1] * i[1] + i[2] * i[2]).sqrt() / dt;
    let torque = (i[3] * i[3] + i[4] * i[4] + i[5] * i[5]).sqrt() / dt;
    (force, torque)
}
