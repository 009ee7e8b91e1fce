//! The kinematic chain from either end, derived from the model.
//!
//! Any serial chain of revolute joints about local z axes can be written as
//! `T(q) = P0 Rz(theta_1) P1 Rz(theta_2) P2 ... Rz(theta_7) P7` with constant
//! transforms `P_k` and `theta_k = sigma_k q_m(k)`. For the model's DH chain
//! (rooted at `End0`) `P0 = I`, `P_k = C_k = Rz(offset_k) Tz(d_k) Tx(a_k) Rx(alpha_k)`,
//! `sigma_k = sign_k` and `m(k) = k`. The chain rooted at `End1` is the
//! inverse of that product: `P0 = C7^-1`, `P_k = C_(7-k)^-1`, `P7 = I`,
//! `sigma_k = -sign_(8-k)`, `m(k) = 8 - k`. Both are the same data type, so
//! FK, the Jacobian and the closed-form IK need no per-direction code.
use crate::{
    ik_closed_form::{reduce_for_lock, ReducedChain},
    model::ArmModel,
    JointVector, Pose, JOINTS,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// An end of the symmetric arm. `End0` is next to joint 1, `End1` next to joint 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArmEnd {
    End0,
    End1,
}

impl ArmEnd {
    pub fn other(self) -> ArmEnd {
        match self {
            ArmEnd::End0 => ArmEnd::End1,
            ArmEnd::End1 => ArmEnd::End0,
        }
    }
    pub fn index(self) -> usize {
        match self {
            ArmEnd::End0 => 0,
            ArmEnd::End1 => 1,
        }
    }
    /// The transform from this end's frame (DH frame 0 for End0, DH frame 7
    /// for End1) to the frame it has when latched to a base, expressed so that
    /// `world_T_end = world_T_base * Rz(roll) * latch_offset()`.
    /// End0's DH frame 0 already has z along the base axis (identity);
    /// End1's DH frame 7 has z pointing out of the arm, i.e. into the base (Rx(pi)).
    pub fn latch_offset(self) -> Pose {
        match self {
            ArmEnd::End0 => Pose::identity(),
            ArmEnd::End1 => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            ),
        }
    }
}

/// A chain rooted at `base` end: `fk(q)` is the pose of the other end's frame
/// in the base end's frame. Fixed size, `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    pub base: ArmEnd,
    /// `P0`: constant transform before the first chain joint.
    pub(crate) head: Pose,
    /// `P1..P7`: constant transform after each chain joint.
    pub(crate) tails: [Pose; JOINTS],
    /// `sigma_k`: `theta_k = sigma_k * q[model_index[k]]`.
    pub(crate) signs: [f64; JOINTS],
    /// Model joint index (0-based) driven by chain joint k.
    pub(crate) model_index: [usize; JOINTS],
    /// The reduced 6R problems for a locked base joint and a locked tip
    /// joint; `None` when the model lacks the three-parallel-axes structure.
    pub(crate) reduced: [Option<ReducedChain>; 2],
}

/// Rotation about the local z axis.
pub(crate) fn rot_z(angle: f64) -> Pose {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle),
    )
}

/// The constant part of a DH row: `Rz(offset) Tz(d) Tx(a) Rx(alpha)`.
pub(crate) fn dh_constant(row: &crate::model::DhRow) -> Pose {
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), row.offset);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), row.alpha);
    let translation = rz * Vector3::new(row.a, 0.0, row.d);
    Isometry3::from_parts(Translation3::from(translation), rz * rx)
}

impl Chain {
    /// Chain rooted at `base`. For `End0` this is the model's DH chain
    /// (fk = T_0^7); for `End1` it is the reversed chain (fk = (T_0^7)^-1).
    pub fn new(model: &ArmModel, base: ArmEnd) -> Chain {
        let constants: [Pose; JOINTS] = std::array::from_fn(|i| dh_constant(&model.rows[i]));
        let (head, tails, signs, model_index) = match base {
            ArmEnd::End0 => (
                Pose::identity(),
                constants,
                std::array::from_fn(|k| model.rows[k].sign),
                std::array::from_fn(|k| k),
            ),
            ArmEnd::End1 => (
                constants[JOINTS - 1].inverse(),
                std::array::from_fn(|k| {
                    if k + 1 < JOINTS {
                        constants[JOINTS - 2 - k].inverse()
                    } else {
                        Pose::identity()
                    }
                }),
                std::array::from_fn(|k| -model.rows[JOINTS - 1 - k].sign),
                std::array::from_fn(|k| JOINTS - 1 - k),
            ),
        };
        let mut chain = Chain {
            base,
            head,
            tails,
            signs,
            model_index,
            reduced: [None, None],
        };
        chain.reduced = [
            reduce_for_lock(&chain, false),
            reduce_for_lock(&chain, true),
        ];
        chain
    }

    /// The angle of chain joint `k` (0-based) for model joint vector `q`.
    #[inline]
    pub(crate) fn theta(&self, k: usize, q: &JointVector) -> f64 {
        self.signs[k] * q[self.model_index[k]]
    }

    /// Pose of the tip end's frame in the base end's frame. No allocation.
    pub fn fk(&self, q: &JointVector) -> Pose {
        let mut pose = self.head;
        for k in 0..JOINTS {
            pose = pose * rot_z(self.theta(k, q)) * self.tails[k];
        }
        pose
    }

    /// The DH frames of the model in order from the chain's base end,
    /// expressed in the base end's frame: `out[0]` is the identity (the base
    /// end's frame), `out[7]` equals `fk(q)`. For an `End0` chain `out[k]` is
    /// DH frame k; for an `End1` chain it is DH frame 7 - k. No allocation.
    pub fn fk_frames(&self, q: &JointVector, out: &mut [Pose; JOINTS + 1]) {
        out[0] = Pose::identity();
        match self.base {
            ArmEnd::End0 => {
                let mut pose = self.head;
                for k in 0..JOINTS {
                    pose = pose * rot_z(self.theta(k, q)) * self.tails[k];
                    out[k + 1] = pose;
                }
            }
            ArmEnd::End1 => {
                let mut pose = self.head;
                for k in 0..JOINTS {
                    pose *= rot_z(self.theta(k, q));
                    out[k + 1] = pose;
                    pose *= self.tails[k];
                }
                out[JOINTS] = pose;
            }
        }
    }

    /// Joint axes (unit z of the frame each chain joint turns in, and a
    /// point on it), in the base frame, plus the tip pose. Used by the
    /// Jacobian. No allocation.
    pub(crate) fn axes(
        &self,
        q: &JointVector,
    ) -> ([Vector3<f64>; JOINTS], [Vector3<f64>; JOINTS], Pose) {
        let mut directions = [Vector3::zeros(); JOINTS];
        let mut points = [Vector3::zeros(); JOINTS];
        let mut pose = self.head;
        for k in 0..JOINTS {
            directions[k] = pose.rotation * Vector3::z();
            points[k] = pose.translation.vector;
            pose = pose * rot_z(self.theta(k, q)) * self.tails[k];
        }
        (directions, points, pose)
    }
}
