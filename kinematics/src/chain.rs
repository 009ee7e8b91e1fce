//! The kinematic chain from either end, derived from the model.
use crate::{model::ArmModel, JointVector, Pose, JOINTS};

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
        todo!()
    }
}

/// A chain rooted at `base` end: `fk(q)` is the pose of the other end's frame
/// in the base end's frame. Fixed size, `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    pub base: ArmEnd,
    // implementation fields are private to the kinematics crate
    _private: [f64; 0],
}

impl Chain {
    /// Chain rooted at `base`. For `End0` this is the model's DH chain
    /// (fk = T_0^7); for `End1` it is the reversed chain (fk = (T_0^7)^-1).
    pub fn new(model: &ArmModel, base: ArmEnd) -> Chain {
        let _ = (model, base);
        todo!()
    }

    /// Pose of the tip end's frame in the base end's frame. No allocation.
    pub fn fk(&self, q: &JointVector) -> Pose {
        let _ = q;
        todo!()
    }

    /// Poses of all joint frames along the chain, base first, tip last
    /// (8 frames: base frame, then after each joint). No allocation.
    pub fn fk_frames(&self, q: &JointVector, out: &mut [Pose; JOINTS + 1]) {
        let _ = (q, out);
        todo!()
    }
}
