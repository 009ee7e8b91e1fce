//! Numeric IK over all seven joints: the fallback and the comparison.
//!
//! Levenberg-Marquardt style damped least squares on the geometric Jacobian
//! (base frame): `dq = J^T (J J^T + mu^2 I)^-1 e`, a step accepted only if
//! it lowers the error (then the damping halves), else the damping grows;
//! joints are clamped to their limits. Fixed-size matrices, no allocation.
use crate::{chain::Chain, error::IkError, model::JointLimits, JointVector, Pose, JOINTS};
use nalgebra::{Matrix6, SMatrix, Vector6};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericIkOptions {
    pub max_iterations: usize,
    pub position_tolerance: f64,
    pub rotation_tolerance: f64,
    pub damping: f64,
}

impl Default for NumericIkOptions {
    fn default() -> Self {
        NumericIkOptions {
            max_iterations: 200,
            position_tolerance: 1e-9,
            rotation_tolerance: 1e-9,
            damping: 1e-2,
        }
    }
}

/// The geometric Jacobian of the chain's tip (rows: linear, angular; base
/// frame) with respect to the model joint vector.
pub fn jacobian(chain: &Chain, q: &JointVector) -> SMatrix<f64, 6, JOINTS> {
    let (directions, points, tip) = chain.axes(q);
    let mut j = SMatrix::<f64, 6, JOINTS>::zeros();
    let p = tip.translation.vector;
    for k in 0..JOINTS {
        let column = chain.model_index[k];
        let s = chain.signs[k];
        let linear = directions[k].cross(&(p - points[k])) * s;
        let angular = directions[k] * s;
        for r in 0..3 {
            j[(r, column)] = linear[r];
            j[(r + 3, column)] = angular[r];
        }
    }
    j
}

fn pose_error(pose: &Pose, target: &Pose) -> Vector6<f64> {
    let dp = target.translation.vector - pose.translation.vector;
    let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

pub fn solve_numeric(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    target: &Pose,
    initial: &JointVector,
    options: &NumericIkOptions,
) -> Result<JointVector, IkError> {
    let finite = target
        .translation
        .vector
        .iter()
        .chain(target.rotation.coords.iter())
        .all(|v| v.is_finite());
    if !finite || !initial.iter().all(|v| v.is_finite()) {
        return Err(IkError::NotFinite);
    }
    let clamp = |q: &mut JointVector| {
        for j in 0..JOINTS {
            q[j] = q[j].clamp(limits[j].min, limits[j].max);
        }
    };
    let mut q = *initial;
    clamp(&mut q);
    let mut error = pose_error(&chain.fk(&q), target);
    let mut cost = error.norm_squared();
    let mut mu = options.damping.max(1e-12);
    let mut iterations = 0;
    while iterations < options.max_iterations {
        let (ep, er) = (
            error.fixed_rows::<3>(0).norm(),
            error.fixed_rows::<3>(3).norm(),
        );
        if ep <= options.position_tolerance && er <= options.rotation_tolerance {
            return Ok(q);
        }
        iterations += 1;
        let j = jacobian(chain, &q);
        let a: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * (mu * mu);
        let Some(cholesky) = a.cholesky() else {
            mu *= 4.0;
            continue;
        };
        let mut dq: JointVector = j.transpose() * cholesky.solve(&error);
        let norm = dq.norm();
        if norm > 0.5 {
            dq *= 0.5 / norm;
        }
        let mut trial = q + dq;
        clamp(&mut trial);
        let trial_error = pose_error(&chain.fk(&trial), target);
        let trial_cost = trial_error.norm_squared();
        if trial_cost < cost {
            q = trial;
            error = trial_error;
            cost = trial_cost;
            mu = (mu * 0.5).max(1e-9);
        } else {
            mu = (mu * 4.0).min(1e3);
        }
    }
    let (ep, er) = (
        error.fixed_rows::<3>(0).norm(),
        error.fixed_rows::<3>(3).norm(),
    );
    if ep <= options.position_tolerance && er <= options.rotation_tolerance {
        return Ok(q);
    }
    Err(IkError::NoConvergence {
        iterations,
        position_residual: ep,
        rotation_residual: er,
    })
}
