//! Numeric IK over all seven joints: the fallback and the comparison.
use crate::{chain::Chain, error::IkError, model::JointLimits, JointVector, Pose, JOINTS};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericIkOptions {
    pub max_iterations: usize,
    pub position_tolerance: f64,
    pub rotation_tolerance: f64,
    pub damping: f64,
}

impl Default for NumericIkOptions {
    fn default() -> Self {
        todo!()
    }
}

pub fn solve_numeric(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    target: &Pose,
    initial: &JointVector,
    options: &NumericIkOptions,
) -> Result<JointVector, IkError> {
    let _ = (chain, limits, target, initial, options);
    todo!()
}
