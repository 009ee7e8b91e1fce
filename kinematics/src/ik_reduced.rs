//! The reduced 6R problem of the closed-form IK: its constants, derived
//! once per chain and lock choice, and the solve for up to 8 angle sets.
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
use crate::{chain::Chain, error::IkError, transform::Frame, trig::atan2, Pose};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Below this |sin| of the angle between the wrist axis and the parallel
/// axes, the pose is reported singular.
const WRIST_SINGULARITY: f64 = 1e-7;

/// The planar part's two links stretched out (or folded) beyond their span
/// by at most this much of the law of cosines (|cos elbow| - 1): the target
/// sits on the elbow singularity within the precision of its numbers (a pose
/// copied from `armctl fk`'s six decimals at the straight arm lands here),
/// and it is told as singular, not as out of reach.
const NEAR_STRETCHED: f64 = 1e-5;

/// Constants of the reduced 6R problem for one lock choice, precomputed
/// in the form `canonical_branches` uses them (matrices, and the sines and
/// cosines of the constant angles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ReducedChain {
    /// Solved on the inverse pose (parallel joints were 3, 4, 5 of six).
    pub inverted: bool,
    /// Chain joint index of canonical joint i, and the sign: theta = sign * phi.
    pub joint: [usize; 6],
    pub sign: [f64; 6],
    /// `Q1`'s rotation transposed, its translation, and its z axis.
    r1t: Matrix3<f64>,
    t1: Vector3<f64>,
    u: Vector3<f64>,
    /// `Q4`'s rotation's rows 0 and 2 (as columns), `Q5`'s rotation transposed.
    r4_row0: Vector3<f64>,
    r4_row2: Vector3<f64>,
    r5t: Matrix3<f64>,
    /// `t4 + d5 * z4`: the wrist point in the frame after the parallel joints.
    wrist_offset: Vector3<f64>,
    /// `t1.u + h + d5 * c45`: the wrist point's component along the parallel axes.
    wrist_height: f64,
    lambda: f64,
    /// phi5 = base5 +- acos((z6.n - vz_w4z) / radius5), base5 with its
    /// cosine and sine.
    vz_w4z: f64,
    radius5: f64,
    base5: f64,
    cos_base5: f64,
    sin_base5: f64,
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
    let r4 = q4.rotation.to_rotation_matrix().into_inner();
    let a5 = v.x * w4.x + v.y * w4.y;
    let b5 = v.x * w4.y - v.y * w4.x;
    Some(ReducedChain {
        inverted,
        joint,
        sign,
        r1t: q1.rotation.to_rotation_matrix().into_inner().transpose(),
        t1: q1.translation.vector,
        u,
        r4_row0: r4.row(0).transpose(),
        r4_row2: w4,
        r5t: q5.rotation.to_rotation_matrix().into_inner().transpose(),
        wrist_offset: t4 + meet.z * r4.column(2),
        wrist_height: q1.translation.vector.dot(&u) + h + meet.z * c45,
        lambda,
        vz_w4z: v.z * w4.z,
        radius5: amplitude,
        base5: b5.atan2(a5),
        cos_base5: a5 / amplitude,
        sin_base5: b5 / amplitude,
        gamma: [angle_z(&q2.rotation), angle_z(&q3.rotation)],
        link,
        link_angle: [t2.y.atan2(t2.x), t3.y.atan2(t3.x)],
    })
}

/// Why the branches failed, by priority: limits, then singular, then reach.
#[derive(Default)]
pub(crate) struct Failure {
    pub limits: Option<IkError>,
    pub singular: Option<IkError>,
    pub reach: Option<IkError>,
}

impl Failure {
    pub fn into_error(self) -> IkError {
        self.limits
            .or(self.singular)
            .or(self.reach)
            .unwrap_or(IkError::Singular {
                kind: "no branch passed the forward-kinematics check",
            })
    }
}

/// `Rz(theta)^T v` for `c = cos theta`, `s = sin theta`.
#[inline]
fn unturn(c: f64, s: f64, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(c * v.x + s * v.y, c * v.y - s * v.x, v.z)
}

/// `base +- acos(cosine)` with the cosine and sine of each, from those of
/// `base` and from `cosine` itself: one arc tangent, no further trigonometry.
#[inline]
fn plus_minus_acos(base: f64, cos_base: f64, sin_base: f64, cosine: f64) -> [(f64, f64, f64); 2] {
    let cosine = cosine.clamp(-1.0, 1.0);
    let sine = ((1.0 - cosine) * (1.0 + cosine)).sqrt();
    let spread = atan2(sine, cosine);
    [
        (
            base + spread,
            cos_base * cosine - sin_base * sine,
            sin_base * cosine + cos_base * sine,
        ),
        (
            base - spread,
            cos_base * cosine + sin_base * sine,
            sin_base * cosine - cos_base * sine,
        ),
    ]
}

/// The canonical 6R solve; writes up to 8 angle sets, returns how many.
/// Each angle comes from one arc tangent (`trig::atan2`, inlined; an arc
/// cosine is the arc tangent of the sine the solve needs anyway); the
/// rotations built from the angles use sines and cosines known from the same
/// vectors. Lengths are plain square roots, not `hypot`: every vector here
/// is a unit vector or within the reach bound, so nothing overflows.
pub(crate) fn canonical_branches(
    r: &ReducedChain,
    m: &Frame,
    out: &mut [[f64; 6]; 8],
    failure: &mut Failure,
) -> usize {
    let z6: Vector3<f64> = m.r.column(2).into();
    let wrist = m.t + r.lambda * z6;
    // 1. phi1 from the wrist point's height along the parallel axes.
    let a = wrist.x * r.u.x + wrist.y * r.u.y;
    let b = wrist.y * r.u.x - wrist.x * r.u.y;
    let rhs = r.wrist_height - wrist.z * r.u.z;
    let radius = (a * a + b * b).sqrt();
    if radius < 1e-12 {
        failure.singular = Some(IkError::Singular {
            kind: "wrist point on the axis of the first free joint",
        });
        return 0;
    }
    let c1 = rhs / radius;
    if c1.abs() > 1.0 + 1e-12 {
        failure.reach = Some(IkError::WristNearAxis {
            distance: radius,
            min_distance: rhs.abs(),
        });
        return 0;
    }
    let [l1, l2] = r.link;
    let mut count = 0;
    for (phi1, c, s) in plus_minus_acos(atan2(b, a), a / radius, b / radius, c1) {
        // 2. phi5 from the angle between the last axis and the parallel axes.
        let c5 = (unturn(c, s, &z6).dot(&r.u) - r.vz_w4z) / r.radius5;
        if c5.abs() > 1.0 + 1e-12 {
            failure.reach = Some(IkError::WristOutOfReach { cosine: c5 });
            continue;
        }
        // The target rotation and the wrist in the frame after Q1.
        let rm = &m.r;
        let turned = Matrix3::from_rows(&[
            c * rm.row(0) + s * rm.row(1),
            c * rm.row(1) - s * rm.row(0),
            rm.row(2).into(),
        ]);
        let n_mat = r.r1t * turned;
        let wrist_local = r.r1t * (unturn(c, s, &wrist) - r.t1);
        let bv: Vector3<f64> = n_mat.row(2).transpose();
        let bv_xy2 = bv.x * bv.x + bv.y * bv.y;
        if bv_xy2 < WRIST_SINGULARITY * WRIST_SINGULARITY {
            failure.singular = Some(IkError::Singular {
                kind: "wrist axis parallel to the parallel axes",
            });
            continue;
        }
        for (phi5, c, s) in plus_minus_acos(r.base5, r.cos_base5, r.sin_base5, c5) {
            // 3. phi6 and the sum of the parallel angles; `av` and `x0` are
            // rows 2 and 0 of `R4 Rz(phi5) R5`.
            let av = r.r5t * unturn(c, s, &r.r4_row2);
            let av_xy2 = av.x * av.x + av.y * av.y;
            if av_xy2 < WRIST_SINGULARITY * WRIST_SINGULARITY {
                failure.singular = Some(IkError::Singular {
                    kind: "wrist axis parallel to the parallel axes",
                });
                continue;
            }
            // phi6 is the angle of `av` less that of `bv` (in the xy plane).
            let (c6, s6) = (av.x * bv.x + av.y * bv.y, av.y * bv.x - av.x * bv.y);
            let phi6 = atan2(s6, c6);
            let scale = 1.0 / (av_xy2 * bv_xy2).sqrt();
            let (c6, s6) = (c6 * scale, s6 * scale);
            let y = unturn(c6, s6, &(r.r5t * unturn(c, s, &r.r4_row0)));
            let (sum_c, sum_s) = ((n_mat.row(0) * y).x, (n_mat.row(1) * y).x);
            let sum = atan2(sum_s, sum_c);
            // 4. the planar 3R.
            let norm = (sum_c * sum_c + sum_s * sum_s).sqrt();
            let (cs, ss) = (sum_c / norm, sum_s / norm);
            let o = &r.wrist_offset;
            let dx = wrist_local.x - (cs * o.x - ss * o.y);
            let dy = wrist_local.y - (ss * o.x + cs * o.y);
            let distance2 = dx * dx + dy * dy;
            let cos_elbow = (distance2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
            if cos_elbow.abs() > 1.0 + NEAR_STRETCHED {
                failure.reach = Some(IkError::OutOfReach {
                    distance: distance2.sqrt(),
                    min_reach: (l1 - l2).abs(),
                    max_reach: l1 + l2,
                });
                continue;
            }
            if cos_elbow.abs() > 1.0 + 1e-9 {
                failure.singular = Some(IkError::Singular {
                    kind: "the two links between the parallel joints are stretched out (or folded) to within 1e-5 of their span: the elbow singularity",
                });
                continue;
            }
            let cos_elbow = cos_elbow.clamp(-1.0, 1.0);
            let sin_elbow = ((1.0 - cos_elbow) * (1.0 + cos_elbow)).sqrt();
            let elbow = atan2(sin_elbow, cos_elbow);
            let toward = atan2(dy, dx);
            let bend = atan2(l2 * sin_elbow, l1 + l2 * cos_elbow);
            for (delta, bend) in [(elbow, bend), (-elbow, -bend)] {
                let psi1 = toward - bend;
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
