//! Closed-form IK with one end joint locked: three parallel axes remain,
//! up to 8 branches (the solve itself is in `ik_reduced`). Every returned
//! branch is checked by FK of the returned vector against the target
//! (`BranchCheck`: the whole chain, with the products the branches share
//! formed once).
use crate::{
    chain::{BranchCheck, Chain},
    error::IkError,
    ik_reduced::{canonical_branches, Failure},
    model::JointLimits,
    transform::{Frame, GapBound},
    trig::sin_cos,
    JointVector, Pose, JOINTS,
};
use std::f64::consts::PI;

/// Largest FK residual (m, rad) a returned branch may have.
pub const BRANCH_TOLERANCE: f64 = 1e-9;
const BRANCH_BOUND: GapBound = GapBound::new(BRANCH_TOLERANCE);

/// Which joint is held fixed, relative to the chain: the joint next to the
/// chain's base end or next to its tip end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LockedJoint {
    Base(f64),
    Tip(f64),
}

impl LockedJoint {
    /// The locked value (rad, model convention for that joint).
    pub fn value(self) -> f64 {
        match self {
            LockedJoint::Base(v) | LockedJoint::Tip(v) => v,
        }
    }
    /// The chain joint index (0-based, along the chain) that is locked.
    pub fn chain_joint(self) -> usize {
        match self {
            LockedJoint::Base(_) => 0,
            LockedJoint::Tip(_) => JOINTS - 1,
        }
    }
    /// The model joint index (0-based) that is locked in `chain`.
    pub fn model_joint(self, chain: &Chain) -> usize {
        chain.model_index[self.chain_joint()]
    }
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

/// `value + 2 pi k` inside the limits, nearest to `reference`.
pub(crate) fn wrap_into_limits(value: f64, limits: &JointLimits, reference: f64) -> Option<f64> {
    // Fast path: the shift by whole turns that brings `value` within 3 rad
    // of `reference` is the unique nearest candidate (every other one is
    // more than 2 pi - 3 > pi away), so when it is inside the limits it is
    // what the search below returns. `ROUNDER` rounds without a call to
    // `round`; outside 2^51 turns, or at NaN, the comparison fails.
    const ROUNDER: f64 = 6_755_399_441_055_744.0;
    let turns = ((reference - value) * (0.5 / PI) + ROUNDER) - ROUNDER;
    let near = value + (2.0 * PI) * turns;
    if (near - reference).abs() < 3.0 && near >= limits.min && near <= limits.max {
        return Some(near);
    }
    let base = value + (2.0 * PI) * ((reference - value) / (2.0 * PI)).round();
    let mut best: Option<f64> = None;
    for k in -2..=2 {
        let candidate = base + (2.0 * PI) * f64::from(k);
        if candidate >= limits.min && candidate <= limits.max {
            match best {
                Some(b) if (b - reference).abs() <= (candidate - reference).abs() => {}
                _ => best = Some(candidate),
            }
        }
    }
    best
}

/// Position and rotation residuals of `q` against `target`.
pub fn residuals(chain: &Chain, q: &JointVector, target: &Pose) -> (f64, f64) {
    chain.fk_frame(q).gap(&Frame::from_pose(target))
}

fn is_finite_pose(pose: &Pose) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}

/// The branches of one closed-form solve, wrapped into the limits but not
/// yet checked, and the FK check: the locked joint folded, once, into the
/// frames before and after the six free joints.
struct Candidates {
    branches: [JointVector; 8],
    len: usize,
    failure: Failure,
    check: BranchCheck,
}

impl Candidates {
    /// The FK check of `q` itself (not of the angles it was made from):
    /// position and rotation residuals below `BRANCH_TOLERANCE`. A failure
    /// is remembered as the reason if no branch passes.
    fn check(&mut self, chain: &Chain, q: &JointVector) -> bool {
        let ok = q.iter().all(|v| v.is_finite()) && self.check.passes(chain, q);
        if !ok && self.failure.singular.is_none() {
            self.failure.singular = Some(IkError::Singular {
                kind: "branch inaccurate near a singularity",
            });
        }
        ok
    }
}

fn candidates(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    target: &Pose,
    lock: LockedJoint,
) -> Result<Candidates, IkError> {
    if !is_finite_pose(target) || !lock.value().is_finite() {
        return Err(IkError::NotFinite);
    }
    let reach = chain.reach_bound();
    let t = &target.translation.vector;
    if t.norm_squared() > reach * reach {
        // hypot: no overflow for a target of 1e300 m.
        let distance = t.x.hypot(t.y).hypot(t.z);
        return Err(IkError::BeyondReach { distance, reach });
    }
    let tip = matches!(lock, LockedJoint::Tip(_));
    let Some(reduced) = chain.reduced[usize::from(tip)] else {
        return Err(IkError::UnsupportedModel {
            reason: "with this joint locked the other six lack three parallel axes and an intersecting wrist",
        });
    };
    let locked_chain = lock.chain_joint();
    let locked_model = chain.model_index[locked_chain];
    let lock_value = lock.value();
    let locked_limits = &limits[locked_model];
    if lock_value < locked_limits.min || lock_value > locked_limits.max {
        return Err(IkError::OutsideLimits {
            joint: locked_model + 1,
            value: lock_value,
            min: locked_limits.min,
            max: locked_limits.max,
        });
    }
    // The locked joint folded into the constant frames before and after the
    // six free joints: as plain products (`before`, `after`) for the reduced
    // problem's pose, in the chain's link form (`head`, `tail`) for the FK
    // check of every branch.
    let lock_theta = chain.signs[locked_chain] * lock_value;
    let (s, c) = sin_cos(lock_theta);
    let tails = &chain.tail_frames;
    let (before, after) = if tip {
        (chain.head_frame, tails[5].turn_then(c, s, &tails[6]))
    } else {
        (chain.head_frame.turn_then(c, s, &tails[0]), tails[6])
    };
    let (first, head, tail) = chain.fold_lock(tip, lock_theta);
    let target_frame = Frame::from_pose(target);
    let m = if reduced.inverted {
        after.then(&target_frame.inverse()).then(&before)
    } else {
        before.inverse().then(&target_frame).then(&after.inverse())
    };

    // The branches share the joints outside the three parallel ones, which
    // are free joints 1..4 of the chain (2..5 when solved on the inverse).
    let split = 1 + usize::from(reduced.inverted);
    let mut out = Candidates {
        branches: [JointVector::zeros(); 8],
        len: 0,
        failure: Failure::default(),
        check: BranchCheck::new(chain, first, split, head, tail, target_frame, BRANCH_BOUND),
    };
    let mut phis = [[0.0; 6]; 8];
    let count = canonical_branches(&reduced, &m, &mut phis, &mut out.failure);
    'branches: for phi in &phis[..count] {
        let mut q = JointVector::zeros();
        q[locked_model] = lock_value;
        for (i, angle) in phi.iter().enumerate() {
            let k = reduced.joint[i];
            q[chain.model_index[k]] = chain.signs[k] * reduced.sign[i] * angle;
        }
        for j in 0..JOINTS {
            if j == locked_model {
                continue;
            }
            match wrap_into_limits(q[j], &limits[j], 0.0) {
                Some(v) => q[j] = v,
                None => {
                    if out.failure.limits.is_none() {
                        out.failure.limits = Some(IkError::OutsideLimits {
                            joint: j + 1,
                            value: q[j],
                            min: limits[j].min,
                            max: limits[j].max,
                        });
                    }
                    continue 'branches;
                }
            }
        }
        out.branches[out.len] = q;
        out.len += 1;
    }
    Ok(out)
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
    let mut found = candidates(chain, limits, target, lock)?;
    let mut out = IkSolutions {
        solutions: [JointVector::zeros(); 8],
        len: 0,
    };
    for i in 0..found.len {
        let q = found.branches[i];
        if found.check(chain, &q) {
            out.solutions[out.len] = q;
            out.len += 1;
        }
    }
    if out.len == 0 {
        return Err(found.failure.into_error());
    }
    Ok(out)
}

/// Per-tick use: the branch nearest to `previous`, with the locked joint at
/// the value given by `lock`; every joint is wrapped by 2*pi to the value
/// nearest its previous one within the limits. Refused with `StepTooLarge`
/// if any joint would move more than `max_velocity * dt` from `previous`.
/// The branches are checked by FK in order of distance, and the first that
/// passes is the answer: the nearest of the branches `solve_closed_form`
/// returns, usually for one FK check instead of eight. No allocation.
pub fn solve_nearest(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    target: &Pose,
    lock: LockedJoint,
    previous: &JointVector,
    dt: f64,
) -> Result<JointVector, IkError> {
    if !previous.iter().all(|v| v.is_finite()) || !dt.is_finite() {
        return Err(IkError::NotFinite);
    }
    let mut found = candidates(chain, limits, target, lock)?;
    let mut distances = [f64::INFINITY; 8];
    for (q, distance_slot) in found.branches[..found.len].iter_mut().zip(&mut distances) {
        for j in 0..JOINTS {
            if let Some(v) = wrap_into_limits(q[j], &limits[j], previous[j]) {
                q[j] = v;
            }
        }
        let distance = (*q - previous).norm_squared();
        // A NaN branch fails its check; it is only tried last.
        *distance_slot = if distance.is_nan() {
            f64::INFINITY
        } else {
            distance
        };
    }
    let mut tried = [false; 8];
    let q = loop {
        // The untried branch nearest to `previous`; the first on ties.
        let mut pick: Option<usize> = None;
        for i in 0..found.len {
            if !tried[i] && pick.is_none_or(|p| distances[i] < distances[p]) {
                pick = Some(i);
            }
        }
        let Some(i) = pick else {
            return Err(found.failure.into_error());
        };
        tried[i] = true;
        let q = found.branches[i];
        if found.check(chain, &q) {
            break q;
        }
    };
    for j in 0..JOINTS {
        let step = (q[j] - previous[j]).abs();
        let max_step = limits[j].max_velocity * dt;
        if step > max_step {
            return Err(IkError::StepTooLarge {
                joint: j + 1,
                step,
                max_step,
            });
        }
    }
    Ok(q)
}
