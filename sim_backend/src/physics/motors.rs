//! The joint motors: force-based (stiffness, damping, torque limit from the
//! options), with the joint limits, in rapier revolute impulse joints.
//!
//! Rapier measures a revolute angle in [-pi, pi], and these joints turn
//! +-270 degrees. So the joint's zero is placed at the *reference*: each
//! written reference re-frames the joint (its frame on the outer link) so
//! that rapier's angle is `sign * (q - q_ref)`, which stays small while the
//! arm tracks; the motor drives it to 0 at the reference velocity, and the
//! limits are the model's limits seen from the reference. The motors have
//! no velocity cap of their own: the setpoint stream is the reference.
use super::model::{dh_transform, RapierArm};
use super::options::PhysicsOptions;
use inchworm_kinematics::{ArmModel, JointVector, JOINTS};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;
use std::f64::consts::FRAC_PI_2;

/// The joint's frame on the inner link: at the inner link's frame origin,
/// its x (rapier's free axis) along that frame's z (the DH joint axis).
fn inner_frame() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -FRAC_PI_2),
    )
}

/// Revolute joint `j` (0-based) whose zero is at `q_ref` (rad), following
/// the reference velocity `qd_ref` (rad/s).
pub fn revolute(
    arm: &ArmModel,
    j: usize,
    q_ref: f64,
    qd_ref: f64,
    options: &PhysicsOptions,
) -> GenericJoint {
    let row = arm.rows[j];
    let limits = arm.limits[j];
    let inner = inner_frame();
    let outer = dh_transform(&row, q_ref).inverse() * inner;
    let a = row.sign * (limits.min - q_ref);
    let b = row.sign * (limits.max - q_ref);
    GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
        .local_frame1(super::convert::to_rapier(&inner))
        .local_frame2(super::convert::to_rapier(&outer))
        .limits(JointAxis::AngX, [a.min(b), a.max(b)])
        .motor_model(JointAxis::AngX, MotorModel::ForceBased)
        .set_motor(
            JointAxis::AngX,
            0.0,
            row.sign * qd_ref,
            options.stiffness[j],
            options.damping[j],
        )
        .motor_max_force(JointAxis::AngX, options.torque_limit[j])
        .build()
}

/// Point every joint at a new reference.
pub fn set_reference(
    rapier: &mut RapierArm,
    arm: &ArmModel,
    q_ref: &JointVector,
    qd_ref: &JointVector,
    options: &PhysicsOptions,
) {
    for j in 0..JOINTS {
        if let Some(joint) = rapier.joints.get_mut(rapier.revolutes[j], true) {
            joint.data = revolute(arm, j, q_ref[j], qd_ref[j], options);
        }
    }
}

/// Joint positions, velocities and motor torques as an encoder and a
/// current sensor would report them, given the reference the joints are
/// framed at. Rapier does not hand back a motor's impulse, so the torque is
/// the motor law evaluated on the measured state:
/// `clamp(k (q_ref - q) + c (qd_ref - qd), +-limit)`.
pub fn measure(
    rapier: &RapierArm,
    arm: &ArmModel,
    q_ref: &JointVector,
    qd_ref: &JointVector,
    options: &PhysicsOptions,
) -> (JointVector, JointVector, JointVector) {
    let mut q = JointVector::zeros();
    let mut qd = JointVector::zeros();
    let mut effort = JointVector::zeros();
    for j in 0..JOINTS {
        let sign = arm.rows[j].sign;
        let inner = &rapier.bodies[rapier.links[j]];
        let outer = &rapier.bodies[rapier.links[j + 1]];
        let Some(joint) = rapier.joints.get(rapier.revolutes[j]) else {
            continue;
        };
        let rot1 = *inner.rotation() * joint.data.local_frame1.rotation;
        let rot2 = *outer.rotation() * joint.data.local_frame2.rotation;
        let err = rot1.inverse() * rot2;
        let half = err.x.clamp(-1.0, 1.0).asin() * 2.0;
        let angle = if rot1.dot(rot2) < 0.0 { -half } else { half };
        q[j] = q_ref[j] + sign * angle;
        let axis = rot1 * Vector::X;
        qd[j] = sign * (outer.angvel() - inner.angvel()).dot(axis);
        let limit = options.torque_limit[j];
        effort[j] = (options.stiffness[j] * (q_ref[j] - q[j])
            + options.damping[j] * (qd_ref[j] - qd[j]))
            .clamp(-limit, limit);
    }
    (q, qd, effort)
}
