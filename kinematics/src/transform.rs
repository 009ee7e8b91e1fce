//! Rigid transforms as a rotation matrix and a translation: the fast path of
//! FK and the closed-form IK.
//!
//! A chain product `P0 Rz(theta_1) P1 ... Rz(theta_7) P7` costs, per joint,
//! one `sin_cos` and a 3x4 matrix product when the constants `P_k` are
//! matrices, against a quaternion from an axis angle and two quaternion
//! products (each rotating a vector too) with `Isometry3`. `Pose` stays the
//! public type; [`Frame::from_pose`] and [`Frame::to_pose`] convert at the
//! boundary.
use crate::Pose;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform `x -> r x + t`. Fixed size, `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    pub r: Matrix3<f64>,
    pub t: Vector3<f64>,
}

impl Frame {
    pub const IDENTITY: Frame = Frame {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        t: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn from_pose(pose: &Pose) -> Frame {
        Frame {
            r: pose.rotation.to_rotation_matrix().into_inner(),
            t: pose.translation.vector,
        }
    }

    pub fn to_pose(self) -> Pose {
        Isometry3::from_parts(
            Translation3::from(self.t),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.r)),
        )
    }

    #[inline]
    pub fn then(&self, next: &Frame) -> Frame {
        Frame {
            r: self.r * next.r,
            t: self.r * next.t + self.t,
        }
    }

    /// `self * Rz(theta) * next` for `c = cos theta`, `s = sin theta`:
    /// turning the first two columns of `self` costs 12 products instead
    /// of a full matrix product.
    #[inline]
    pub fn turn_then(&self, c: f64, s: f64, next: &Frame) -> Frame {
        let (x, y) = (self.r.column(0), self.r.column(1));
        let turned =
            Matrix3::from_columns(&[c * x + s * y, c * y - s * x, self.r.column(2).into()]);
        Frame {
            r: turned * next.r,
            t: turned * next.t + self.t,
        }
    }

    /// `self * Rz(theta)` for `c = cos theta`, `s = sin theta`.
    #[inline]
    pub fn turn(&self, c: f64, s: f64) -> Frame {
        let (x, y) = (self.r.column(0), self.r.column(1));
        Frame {
            r: Matrix3::from_columns(&[c * x + s * y, c * y - s * x, self.r.column(2).into()]),
            t: self.t,
        }
    }

    /// `self * Rz(theta) * link`: 33 products against 48 for a general
    /// `turn_then`, because the link's rotation is about x.
    #[inline]
    pub fn turn_link(&self, c: f64, s: f64, link: &Link) -> Frame {
        let (x0, y0, z) = (self.r.column(0), self.r.column(1), self.r.column(2));
        let x = c * x0 + s * y0;
        let y = c * y0 - s * x0;
        let (cb, sb) = (link.cos_beta, link.sin_beta);
        Frame {
            t: self.t + link.t.x * x + link.t.y * y + link.t.z * z,
            r: Matrix3::from_columns(&[x, cb * y + sb * z, cb * z - sb * y]),
        }
    }

    /// Split into `Rz(before) * link * Rz(after)` (z-x-z angles; the link
    /// keeps the translation, turned by `-before`). Exact to rounding at
    /// every angle: `after` is read from the remainder once `before` and
    /// the link's angle are fixed, so the product reproduces `self` even
    /// where the z-x-z angles are ill conditioned (link angle near 0 or pi).
    pub fn split_z_x_z(&self) -> (f64, Link, f64) {
        let r = &self.r;
        let sin_beta = r[(0, 2)].hypot(r[(1, 2)]);
        let before = if sin_beta > 0.0 {
            r[(0, 2)].atan2(-r[(1, 2)])
        } else {
            0.0
        };
        let beta = sin_beta.atan2(r[(2, 2)]);
        let (sb, cb) = beta.sin_cos();
        let (s0, c0) = before.sin_cos();
        let undo = Frame::IDENTITY.turn(c0, -s0);
        let rest = undo.then(self);
        let link = Link {
            cos_beta: cb,
            sin_beta: sb,
            t: rest.t,
        };
        // rest.r = Rx(beta) Rz(after): its row 0 is (cos after, -sin after, 0).
        let after = (-rest.r[(0, 1)]).atan2(rest.r[(0, 0)]);
        (before, link, after)
    }

    #[inline]
    pub fn inverse(&self) -> Frame {
        let r = self.r.transpose();
        Frame {
            r,
            t: -(r * self.t),
        }
    }

    /// Cosine and sine of the angle of the rotation `self.r^T other.r`
    /// (the angle between the two rotations), unnormalised by a common
    /// factor of 2: `(trace - 1, |vee(D - D^T)|)` with `D = self.r^T other.r`.
    /// Well conditioned at every angle, unlike `acos((trace - 1) / 2)`.
    #[inline]
    fn rotation_gap_parts(&self, other: &Frame) -> (f64, f64) {
        let (cosine, sine_squared) = self.rotation_gap_squared(other);
        (cosine, sine_squared.sqrt())
    }

    /// `rotation_gap_parts` with the sine squared (no square root).
    #[inline]
    fn rotation_gap_squared(&self, other: &Frame) -> (f64, f64) {
        let (a, b) = (&self.r, &other.r);
        let d = |i: usize, j: usize| a.column(i).dot(&b.column(j));
        let cosine = a.component_mul(b).sum() - 1.0;
        let vee = Vector3::new(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
        (cosine, vee.norm_squared())
    }

    /// Position distance (m) and rotation angle (rad) between two frames.
    pub fn gap(&self, other: &Frame) -> (f64, f64) {
        let (cosine, sine) = self.rotation_gap_parts(other);
        ((self.t - other.t).norm(), sine.atan2(cosine))
    }

    /// Whether `gap(other)` is below `tolerance` in both parts, without a
    /// square root or an arc tangent (the tests' reference for `within_at`).
    #[cfg(test)]
    pub fn within(&self, other: &Frame, tolerance: f64) -> bool {
        self.within_at(
            &Vector3::zeros(),
            &other.t,
            &other.r,
            &GapBound::new(tolerance),
        )
    }

    /// `within` for a frame `self` is the middle of: whether the point
    /// `lever` (in `self`'s end frame) lands within the bound of `point`,
    /// and `self.r` within the bound (rad) of `rotation`. With `A self B = T`
    /// wanted, `lever = B.t`, `point = A^-1 T.t` and
    /// `rotation = A.r^T T.r B.r^T`, these are exactly the position and
    /// rotation gaps of `A self B` against `T`.
    #[inline]
    pub fn within_at(
        &self,
        lever: &Vector3<f64>,
        point: &Vector3<f64>,
        rotation: &Matrix3<f64>,
        bound: &GapBound,
    ) -> bool {
        if (self.r * lever + self.t - point).norm_squared() >= bound.squared {
            return false;
        }
        let other = Frame {
            r: *rotation,
            t: *point,
        };
        // `sine < cosine tan` for a positive cosine, squared.
        let (cosine, sine_squared) = self.rotation_gap_squared(&other);
        let most = cosine * bound.tan;
        cosine > 0.0 && sine_squared < most * most
    }
}

/// One small tolerance (m for positions, rad for angles) as
/// `Frame::within_at` compares against it, formed at compile time: its
/// square, and its tangent, since `atan2(s, c) < tolerance` holds exactly
/// when `c > 0` and `s < c tan(tolerance)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GapBound {
    squared: f64,
    tan: f64,
}

impl GapBound {
    /// For `0 < tolerance <= 1e-4`, where `tan x = x + x^3 / 3` to within
    /// `2 x^5 / 15`, below a tenth of a unit in the last place.
    pub const fn new(tolerance: f64) -> GapBound {
        assert!(tolerance > 0.0 && tolerance <= 1e-4);
        GapBound {
            squared: tolerance * tolerance,
            tan: tolerance + tolerance * tolerance * tolerance / 3.0,
        }
    }
}

/// A constant link `[Rx(beta), t]`: the part of a chain's constant
/// transform between two joint rotations once its z rotations are moved into
/// the joint angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Link {
    pub cos_beta: f64,
    pub sin_beta: f64,
    pub t: Vector3<f64>,
}

impl Link {
    pub fn frame(&self) -> Frame {
        Frame::IDENTITY.turn_link(1.0, 0.0, self)
    }

    /// `Rz(theta) * self` for `c = cos theta`, `s = sin theta`: the
    /// `turn_link` of the identity, without its products by 0 and 1.
    #[inline]
    pub fn turned(&self, c: f64, s: f64) -> Frame {
        let (cb, sb) = (self.cos_beta, self.sin_beta);
        let t = &self.t;
        Frame {
            r: Matrix3::new(c, -cb * s, sb * s, s, cb * c, -sb * c, 0.0, sb, cb),
            t: Vector3::new(c * t.x - s * t.y, s * t.x + c * t.y, t.z),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, y: f64, z: f64, rx: f64, ry: f64, rz: f64) -> Pose {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(rx, ry, rz),
        )
    }

    #[test]
    fn products_turns_and_inverses_agree_with_isometries() {
        let a = pose(0.1, -0.2, 0.3, 0.4, -1.1, 2.9);
        let b = pose(-0.5, 0.7, 0.05, -2.0, 0.3, -0.6);
        let theta: f64 = 1.234;
        let rz = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta),
        );
        let (fa, fb) = (Frame::from_pose(&a), Frame::from_pose(&b));
        let (s, c) = theta.sin_cos();
        let cases = [
            (fa.then(&fb), a * b),
            (fa.turn_then(c, s, &fb), a * rz * b),
            (fa.inverse(), a.inverse()),
            (Frame::IDENTITY.turn_then(c, s, &Frame::IDENTITY), rz),
        ];
        for (frame, expected) in cases {
            let (dp, dr) = frame.gap(&Frame::from_pose(&expected));
            assert!(dp < 1e-15 && dr < 1e-15, "{dp} {dr}");
            let back = frame.to_pose();
            assert!((back.translation.vector - expected.translation.vector).norm() < 1e-15);
            assert!(back.rotation.angle_to(&expected.rotation) < 1e-15);
        }
    }

    #[test]
    fn z_x_z_split_reproduces_the_frame_even_near_its_singularities() {
        for (rx, ry, rz) in [
            (0.4, -1.1, 2.9),
            (0.0, 0.0, 0.7),
            (std::f64::consts::PI, 0.0, -0.3),
            (1e-13, 0.0, 1.0),
            (0.0, 1e-9, -2.0),
            (3.0, 0.2, 0.1),
        ] {
            let frame = Frame::from_pose(&pose(0.1, -0.2, 0.3, rx, ry, rz));
            let (before, link, after) = frame.split_z_x_z();
            let (s0, c0) = before.sin_cos();
            let (s1, c1) = after.sin_cos();
            let rebuilt = Frame::IDENTITY.turn_link(c0, s0, &link).turn(c1, s1);
            let (dp, dr) = rebuilt.gap(&frame);
            assert!(dp < 1e-15 && dr < 1e-15, "{rx} {ry} {rz}: {dp} {dr}");
            let (dp, dr) = Frame::IDENTITY
                .turn(c0, s0)
                .then(&link.frame())
                .turn(c1, s1)
                .gap(&frame);
            assert!(dp < 1e-15 && dr < 1e-15);
        }
    }

    #[test]
    fn a_gap_bound_holds_the_tangent_of_its_tolerance() {
        for tolerance in [1e-12, 1e-9, 1.2e-9, 3e-7, 1e-6, 1e-5, 1e-4] {
            let bound = GapBound::new(tolerance);
            let ulp = f64::EPSILON * tolerance;
            assert!((bound.tan - tolerance.tan()).abs() <= ulp, "{tolerance:e}");
            assert_eq!(bound.squared, tolerance * tolerance);
        }
    }

    #[test]
    fn gap_measures_small_and_large_angles_and_within_agrees() {
        let a = Frame::from_pose(&pose(0.1, 0.2, 0.3, 0.3, 0.2, 0.1));
        for angle in [
            0.0,
            3e-10,
            9.9e-10,
            1.01e-9,
            1e-6,
            0.5,
            2.0,
            3.1,
            std::f64::consts::PI - 1e-6,
        ] {
            let turn = UnitQuaternion::from_euler_angles(0.2, -0.7, 0.4).inverse()
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle)
                * UnitQuaternion::from_euler_angles(0.2, -0.7, 0.4);
            let b = a.then(&Frame::from_pose(&Isometry3::from_parts(
                Translation3::identity(),
                turn,
            )));
            let (dp, dr) = a.gap(&b);
            assert!(dp < 1e-15);
            assert!((dr - angle).abs() < 1e-14 * (1.0 + angle), "{angle}: {dr}");
            assert_eq!(a.within(&b, 1e-9), angle < 1e-9, "{angle}");
        }
        let shifted = Frame {
            t: a.t + Vector3::new(0.0, 1.1e-9, 0.0),
            ..a
        };
        assert!(!a.within(&shifted, 1e-9));
        assert!(a.within(&shifted, 1.2e-9));
    }
}
