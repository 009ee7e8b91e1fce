//! The joints' holding brakes: a friction brake per joint that holds the joint
//! where it was engaged against any torque up to the arm file's `brake_torque`
//! and slips beyond it.
//!
//! Modelled with the joint's own force-based motor, re-framed at the anchor
//! (the position it holds): a stiff spring and damper towards the anchor whose
//! torque saturates at the brake torque. Below it the joint stands within
//! `torque / BRAKE_STIFFNESS` of the anchor; beyond it the torque is capped and
//! the joint turns. A friction brake that slipped holds where it has slid to,
//! not where it was engaged, so a joint past the spring's reach has its anchor
//! moved along ([`slip`]); the brake then still holds its full torque.
use super::model::RapierArm;
use super::motors;
use super::options::PhysicsOptions;
use inchworm_kinematics::{ArmModel, JointVector, JOINTS};

/// Stiffness of a brake's hold (N m/rad): a 20 N m brake gives 1 mrad before it slips.
pub const BRAKE_STIFFNESS: f64 = 2.0e4;
/// Damping of a brake's hold (N m s/rad).
pub const BRAKE_DAMPING: f64 = 200.0;

/// The options with every motor turned into its joint's brake.
fn brake_options(arm: &ArmModel, options: &PhysicsOptions) -> PhysicsOptions {
    PhysicsOptions {
        stiffness: [BRAKE_STIFFNESS; JOINTS],
        damping: [BRAKE_DAMPING; JOINTS],
        torque_limit: arm.brake_torques_nm,
        ..*options
    }
}

/// Engage every brake at `anchor` (the joints where they stand).
pub fn engage(
    rapier: &mut RapierArm,
    arm: &ArmModel,
    anchor: &JointVector,
    options: &PhysicsOptions,
) {
    let braked = brake_options(arm, options);
    motors::set_reference(rapier, arm, anchor, &JointVector::zeros(), &braked);
}

/// Joints measured further from their anchor than the brake's spring reaches
/// at its torque have slid: their anchors move to hold where they are. `true`
/// when any did (the joints have been re-framed).
pub fn slip(
    rapier: &mut RapierArm,
    arm: &ArmModel,
    anchor: &mut JointVector,
    options: &PhysicsOptions,
) -> bool {
    let braked = brake_options(arm, options);
    let (q, _, _) = motors::measure(rapier, arm, anchor, &JointVector::zeros(), &braked);
    let mut slid = false;
    for j in 0..JOINTS {
        let reach = arm.brake_torques_nm[j] / BRAKE_STIFFNESS;
        let off = q[j] - anchor[j];
        if off.abs() > reach {
            anchor[j] = q[j] - reach.copysign(off);
            slid = true;
        }
    }
    if slid {
        engage(rapier, arm, anchor, options);
    }
    slid
}

/// The torque each brake holds with now (N m): the spring's, capped at the brake torque.
pub fn torques(
    rapier: &RapierArm,
    arm: &ArmModel,
    anchor: &JointVector,
    options: &PhysicsOptions,
) -> (JointVector, JointVector, JointVector) {
    let braked = brake_options(arm, options);
    motors::measure(rapier, arm, anchor, &JointVector::zeros(), &braked)
}
