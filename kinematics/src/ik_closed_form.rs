//! Closed-form IK with one end joint locked: three parallel axes remain,
//! up to 8 branches.
use crate::{chain::Chain, error::IkError, model::JointLimits, JointVector, Pose, JOINTS};

/// Which joint is held fixed, relative to the chain: the joint next to the
/// chain's base end or next to its tip end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LockedJoint {
    Base(f64),
    Tip(f64),
}

/// Up to 8 solutions, fixed capacity, no heap.
#[derive(Debug, Clone, Copy)]
pub struct IkSolutions {
    pub solutions: [JointVector; 8],
    pub len: usize,
}

impl IkSolutions {
    pub fn as_slice(&self) -> &[JointVector] {
        &self.solutions[..self.len]
    }
}

/// Every branch that reaches `target` (pose of the tip frame in the base
/// frame), each verified by FK. Joint angles wrapped into the limits where a
/// 2*pi shift makes them fit; branches outside limits are dropped. Error says
/// why there is none. No allocation.
pub fn solve_closed_form(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    target: &Pose,
    lock: LockedJoint,
) -> Result<IkSolutions, IkError> {
    let _ = (chain, limits, target, lock);
    todo!()
}

/// Per-tick use: the branch nearest to `previous` (the locked joint locked
/// at its value in `previous`... no: at the value given by `lock`), refused
/// with `StepTooLarge` if any joint would move more than
/// `max_velocity * dt` from `previous`. No allocation.
pub fn solve_nearest(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    target: &Pose,
    lock: LockedJoint,
    previous: &JointVector,
    dt: f64,
) -> Result<JointVector, IkError> {
    let _ = (chain, limits, target, lock, previous, dt);
    todo!()
}
