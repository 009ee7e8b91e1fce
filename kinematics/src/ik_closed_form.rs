//! Closed-form IK with one end joint locked: three parallel axes remain,
//! up to 8 branches.
//!
//! With the locked joint folded into a constant transform, six free joints
//! remain: `M = Rz(phi1) Q1 Rz(phi2) Q2 Rz(phi3) Q3 Rz(phi4) Q4 Rz(phi5) Q5 Rz(phi6)`
//! (written, if needed, for the inverse pose so that the parallel joints are
//! the 2nd, 3rd and 4th). Structure required (checked once in `Chain::new`):
//! `Q2`, `Q3` keep the z axis (joints 2, 3, 4 parallel) and the axes of
//! joints 5 and 6 intersect at the wrist point. Then:
//! 1. the wrist point's component along the parallel axes is fixed, which
//!    gives `phi1` (2 branches);
//! 2. the angle between the last axis and the parallel axes gives `phi5`
//!    (2 branches);
//! 3. `phi6` and the sum of the parallel angles follow from the rotation;
//! 4. the planar 3R (law of cosines) gives `phi2`, `phi3`, `phi4` (2 branches).
use crate::{
    chain::{rot_z, Chain},
    error::IkError,
    model::JointLimits,
    JointVector, Pose, JOINTS,
};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Largest FK residual (m, rad) a returned branch may have.
pub const BRANCH_TOLERANCE: f64 = 1e-9;

/// Below this |sin| of the angle between the wrist axis and the parallel
/// axes, the pose is reported singular.
const WRIST_SINGULARITY: f64 = 1e-7;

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

/// Constants of the reduced 6R problem for one lock choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ReducedChain {
    /// Solved on the inverse pose (parallel joints were 3, 4, 5 of six).
    inverted: bool,
    /// Chain joint index of canonical joint i, and the sign: theta = sign * phi.
    joint: [usize; 6],
    sign: [f64; 6],
    r1: UnitQuaternion<f64>,
    t1: Vector3<f64>,
    u: Vector3<f64>,
    r4: UnitQuaternion<f64>,
    t4: Vector3<f64>,
    r5: UnitQuaternion<f64>,
    /// `t1.u + h + d5 * c45`: the wrist point's component along the parallel axes.
    wrist_height: f64,
    lambda: f64,
    d5: f64,
    gamma: [f64; 2],
    link: [f64; 2],
    link_angle: [f64; 2],
}

fn keeps_z(pose: &Pose) -> bool {
    (pose.rotation * Vector3::z() - Vector3::z()).norm() < 1e-9
}

/// The reduced problem for a locked base joint (`tip = false`) or tip joint,
/// or `None` if the model lacks the structure.
pub(crate) fn reduce_for_lock(chain: &Chain, tip: bool) -> Option<ReducedChain> {
    let first = if tip { 0 } else { 1 };
    let mut inner: [Pose; 5] = std::array::from_fn(|i| chain.tails[first + i]);
    let mut joint: [usize; 6] = std::array::from_fn(|i| first + i);
    let mut sign = [1.0; 6];
    let mut inverted = false;
    if !(keeps_z(&inner[1]) && keeps_z(&inner[2])) {
        inverted = true;
        inner = std::array::from_fn(|i| chain.tails[first + 4 - i].inverse());
        joint = std::array::from_fn(|i| first + 5 - i);
        sign = [-1.0; 6];
        if !(keeps_z(&inner[1]) && keeps_z(&inner[2])) {
            return None;
        }
    }
    let [q1, q2, q3, q4, q5] = inner;
    let u = q1.rotation * Vector3::z();
    if u.z.abs() > 1.0 - 1e-9 {
        return None;
    }
    let v = q5.rotation * Vector3::z();
    let t5 = q5.translation.vector;
    let vxy2 = v.x * v.x + v.y * v.y;
    if vxy2 < 1e-12 {
        return None;
    }
    let lambda = -(t5.x * v.x + t5.y * v.y) / vxy2;
    let meet = t5 + lambda * v;
    if meet.x.hypot(meet.y) > 1e-9 {
        return None;
    }
    let w4 = q4.rotation.inverse() * Vector3::z();
    let amplitude = (v.x * w4.x + v.y * w4.y).hypot(v.x * w4.y - v.y * w4.x);
    if amplitude < 1e-9 {
        return None;
    }
    let (t2, t3) = (q2.translation.vector, q3.translation.vector);
    let link = [t2.x.hypot(t2.y), t3.x.hypot(t3.y)];
    if link[0] < 1e-9 || link[1] < 1e-9 {
        return None;
    }
    let angle_z = |q: &UnitQuaternion<f64>| {
        let x = q * Vector3::x();
        x.y.atan2(x.x)
    };
    let t4 = q4.translation.vector;
    let c45 = (q4.rotation * Vector3::z()).z;
    let h = t2.z + t3.z + t4.z;
    Some(ReducedChain {
        inverted,
        joint,
        sign,
        r1: q1.rotation,
        t1: q1.translation.vector,
        u,
        r4: q4.rotation,
        t4,
        r5: q5.rotation,
        wrist_height: q1.translation.vector.dot(&u) + h + meet.z * c45,
        lambda,
        d5: meet.z,
        gamma: [angle_z(&q2.rotation), angle_z(&q3.rotation)],
        link,
        link_angle: [t2.y.atan2(t2.x), t3.y.atan2(t3.x)],
    })
}

/// Why the branches failed, by priority: limits, then singular, then reach.
#[derive(Default)]
struct Failure {
    limits: Option<IkError>,
    singular: Option<IkError>,
    reach: Option<IkError>,
}

impl Failure {
    fn into_error(self) -> IkError {
        self.limits
            .or(self.singular)
            .or(self.reach)
            .unwrap_or(IkError::Singular {
                kind: "no branch passed the forward-kinematics check",
            })
    }
}

/// `value + 2 pi k` inside the limits, nearest to `reference`.
pub(crate) fn wrap_into_limits(value: f64, limits: &JointLimits, reference: f64) -> Option<f64> {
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
    let pose = chain.fk(q);
    let position = (pose.translation.vector - target.translation.vector).norm();
    let rotation = pose.rotation.angle_to(&target.rotation);
    (position, rotation)
}

fn is_finite_pose(pose: &Pose) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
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
    if !is_finite_pose(target) || !lock.value().is_finite() {
        return Err(IkError::NotFinite);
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
    let lock_theta = chain.signs[locked_chain] * lock_value;
    let (q0, q6) = if tip {
        (
            chain.head,
            chain.tails[5] * rot_z(lock_theta) * chain.tails[6],
        )
    } else {
        (
            chain.head * rot_z(lock_theta) * chain.tails[0],
            chain.tails[6],
        )
    };
    let m = if reduced.inverted {
        q6 * target.inverse() * q0
    } else {
        q0.inverse() * target * q6.inverse()
    };

    let mut out = IkSolutions {
        solutions: [JointVector::zeros(); 8],
        len: 0,
    };
    let mut failure = Failure::default();
    let mut phis = [[0.0; 6]; 8];
    let count = canonical_branches(&reduced, &m, &mut phis, &mut failure);
    for phi in &phis[..count] {
        let mut q = JointVector::zeros();
        q[locked_model] = lock_value;
        for (i, angle) in phi.iter().enumerate() {
            let k = reduced.joint[i];
            q[chain.model_index[k]] = chain.signs[k] * reduced.sign[i] * angle;
        }
        let mut inside = true;
        for j in 0..JOINTS {
            if j == locked_model {
                continue;
            }
            match wrap_into_limits(q[j], &limits[j], 0.0) {
                Some(v) => q[j] = v,
                None => {
                    inside = false;
                    if failure.limits.is_none() {
                        failure.limits = Some(IkError::OutsideLimits {
                            joint: j + 1,
                            value: q[j],
                            min: limits[j].min,
                            max: limits[j].max,
                        });
                    }
                    break;
                }
            }
        }
        if !inside {
            continue;
        }
        let (position, rotation) = residuals(chain, &q, target);
        if position < BRANCH_TOLERANCE
            && rotation < BRANCH_TOLERANCE
            && q.iter().all(|v| v.is_finite())
        {
            out.solutions[out.len] = q;
            out.len += 1;
        } else if failure.singular.is_none() {
            failure.singular = Some(IkError::Singular {
                kind: "branch inaccurate near a singularity",
            });
        }
    }
    if out.len == 0 {
        return Err(failure.into_error());
    }
    Ok(out)
}

/// The canonical 6R solve; writes up to 8 angle sets, returns how many.
fn canonical_branches(
    r: &ReducedChain,
    m: &Pose,
    out: &mut [[f64; 6]; 8],
    failure: &mut Failure,
) -> usize {
    let z6 = m.rotation * Vector3::z();
    let wrist = m.translation.vector + r.lambda * z6;
    let rm: Matrix3<f64> = m.rotation.to_rotation_matrix().into_inner();
    // 1. phi1 from the wrist point's height along the parallel axes.
    let a = wrist.x * r.u.x + wrist.y * r.u.y;
    let b = wrist.y * r.u.x - wrist.x * r.u.y;
    let rhs = r.wrist_height - wrist.z * r.u.z;
    let radius = a.hypot(b);
    if radius < 1e-12 {
        failure.singular = Some(IkError::Singular {
            kind: "wrist point on the axis of the first free joint",
        });
        return 0;
    }
    let c1 = rhs / radius;
    if c1.abs() > 1.0 + 1e-12 {
        failure.reach = Some(IkError::OutOfReach {
            distance: radius,
            min_reach: rhs.abs(),
            max_reach: f64::INFINITY,
        });
        return 0;
    }
    let base1 = b.atan2(a);
    let spread1 = c1.clamp(-1.0, 1.0).acos();
    let v = r.r5 * Vector3::z();
    let w4 = r.r4.inverse() * Vector3::z();
    let a5 = v.x * w4.x + v.y * w4.y;
    let b5 = v.x * w4.y - v.y * w4.x;
    let radius5 = a5.hypot(b5);
    let mut count = 0;
    for phi1 in [base1 + spread1, base1 - spread1] {
        let rz1 = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi1);
        let r_f2 = rz1 * r.r1;
        let o_f2 = rz1 * r.t1;
        let n = rz1 * r.u;
        // 2. phi5 from the angle between the last axis and the parallel axes.
        let c5 = (z6.dot(&n) - v.z * w4.z) / radius5;
        if c5.abs() > 1.0 + 1e-12 {
            failure.reach = Some(IkError::WristOutOfReach { cosine: c5 });
            continue;
        }
        let base5 = b5.atan2(a5);
        let spread5 = c5.clamp(-1.0, 1.0).acos();
        let n_mat: Matrix3<f64> = r_f2.to_rotation_matrix().into_inner().transpose() * rm;
        for phi5 in [base5 + spread5, base5 - spread5] {
            let x = (r.r4 * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi5) * r.r5)
                .to_rotation_matrix()
                .into_inner();
            // 3. phi6 and the sum of the parallel angles.
            let av = x.row(2).transpose();
            let bv = n_mat.row(2).transpose();
            if av.x.hypot(av.y) < WRIST_SINGULARITY || bv.x.hypot(bv.y) < WRIST_SINGULARITY {
                failure.singular = Some(IkError::Singular {
                    kind: "wrist axis parallel to the parallel axes",
                });
                continue;
            }
            let phi6 = av.y.atan2(av.x) - bv.y.atan2(bv.x);
            let (s6, c6) = phi6.sin_cos();
            let rz6_inv = Matrix3::new(c6, s6, 0.0, -s6, c6, 0.0, 0.0, 0.0, 1.0);
            let rz_sum = n_mat * rz6_inv * x.transpose();
            let sum = rz_sum[(1, 0)].atan2(rz_sum[(0, 0)]);
            // 4. the planar 3R.
            let rz_sum_q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sum);
            let z_f5 = r_f2 * (rz_sum_q * (r.r4 * Vector3::z()));
            let o_f5 = wrist - r.d5 * z_f5;
            let d = r_f2.inverse() * (o_f5 - o_f2) - rz_sum_q * r.t4;
            let distance = d.x.hypot(d.y);
            let [l1, l2] = r.link;
            let cos_elbow = (distance * distance - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
            if cos_elbow.abs() > 1.0 + 1e-9 {
                failure.reach = Some(IkError::OutOfReach {
                    distance,
                    min_reach: (l1 - l2).abs(),
                    max_reach: l1 + l2,
                });
                continue;
            }
            let elbow = cos_elbow.clamp(-1.0, 1.0).acos();
            for delta in [elbow, -elbow] {
                let psi1 = d.y.atan2(d.x) - (l2 * delta.sin()).atan2(l1 + l2 * delta.cos());
                let phi2 = psi1 - r.link_angle[0];
                let phi3 = psi1 + delta - phi2 - r.gamma[0] - r.link_angle[1];
                let phi4 = sum - phi2 - phi3 - r.gamma[0] - r.gamma[1];
                out[count] = [phi1, phi2, phi3, phi4, phi5, phi6];
                count += 1;
            }
        }
    }
    count
}

/// Per-tick use: the branch nearest to `previous`, with the locked joint at
/// the value given by `lock`; every joint is wrapped by 2*pi to the value
/// nearest its previous one within the limits. Refused with `StepTooLarge`
/// if any joint would move more than `max_velocity * dt` from `previous`.
/// No allocation.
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
    let all = solve_closed_form(chain, limits, target, lock)?;
    let mut best: Option<(f64, JointVector)> = None;
    for branch in all.as_slice() {
        let mut q = *branch;
        for j in 0..JOINTS {
            if let Some(v) = wrap_into_limits(q[j], &limits[j], previous[j]) {
                q[j] = v;
            }
        }
        let distance = (q - previous).norm_squared();
        if best.is_none_or(|(d, _)| distance < d) {
            best = Some((distance, q));
        }
    }
    let Some((_, q)) = best else {
        return Err(IkError::Singular { kind: "no branch" });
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
