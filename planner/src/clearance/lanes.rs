//! The inner kernels of the sphere check over fixed-size `f32` lanes: plain
//! loops over `[f32; LANES]` that the compiler turns into vector code on
//! stable Rust (no intrinsics, no allocation). Written here rather than
//! taken from `wide` because the kernels are a handful of multiply-adds and
//! compares that auto-vectorise as they are; a crate would add a type layer
//! and nothing else.

/// Spheres tested together.
pub const LANES: usize = 8;

/// An oriented box in the chain's base frame, in `f32`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneBox {
    pub center: [f32; 3],
    /// The box's own axes as rows (box frame from the chain's base frame).
    pub axes: [[f32; 3]; 3],
    pub half: [f32; 3],
}

/// Spheres in structure-of-arrays form, one lane each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneSpheres {
    pub x: [f32; LANES],
    pub y: [f32; LANES],
    pub z: [f32; LANES],
    /// The sphere's radius plus the clearance it must keep (m).
    pub reach: [f32; LANES],
}

impl LaneSpheres {
    /// Unused lanes sit at the origin with a negative reach: never "too close".
    pub const EMPTY: LaneSpheres = LaneSpheres {
        x: [0.0; LANES],
        y: [0.0; LANES],
        z: [0.0; LANES],
        reach: [-1.0; LANES],
    };

    pub fn set(&mut self, lane: usize, center: [f32; 3], reach: f32) {
        self.x[lane] = center[0];
        self.y[lane] = center[1];
        self.z[lane] = center[2];
        self.reach[lane] = reach;
    }
}

/// Per lane: whether the sphere comes closer to the box than its reach
/// (its surface within the clearance of the box, or inside it).
// Indexed lanes are the form the compiler vectorises.
#[allow(clippy::needless_range_loop)]
#[inline]
pub fn too_close_to_box(s: &LaneSpheres, b: &LaneBox) -> [bool; LANES] {
    let mut out = [false; LANES];
    for i in 0..LANES {
        let dx = s.x[i] - b.center[0];
        let dy = s.y[i] - b.center[1];
        let dz = s.z[i] - b.center[2];
        let mut d2 = 0.0f32;
        for k in 0..3 {
            let p = b.axes[k][0] * dx + b.axes[k][1] * dy + b.axes[k][2] * dz;
            let e = (p.abs() - b.half[k]).max(0.0);
            d2 += e * e;
        }
        let r = s.reach[i];
        out[i] = r >= 0.0 && d2 < r * r;
    }
    out
}

/// Per lane: whether the sphere comes within `reach` (its own reach plus the
/// other sphere's radius) of the point `p`.
#[allow(clippy::needless_range_loop)]
#[inline]
pub fn too_close_to_point(s: &LaneSpheres, p: [f32; 3], radius: f32) -> [bool; LANES] {
    let mut out = [false; LANES];
    for i in 0..LANES {
        let dx = s.x[i] - p[0];
        let dy = s.y[i] - p[1];
        let dz = s.z[i] - p[2];
        let r = s.reach[i] + radius;
        out[i] = s.reach[i] >= 0.0 && dx * dx + dy * dy + dz * dz < r * r;
    }
    out
}

/// The first lane set, if any.
#[inline]
pub fn first(mask: &[bool; LANES]) -> Option<usize> {
    mask.iter().position(|&m| m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> LaneBox {
        LaneBox {
            center: [0.0; 3],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            half: [1.0, 1.0, 1.0],
        }
    }

    #[test]
    fn a_sphere_is_too_close_exactly_when_the_box_is_within_its_reach() {
        let mut s = LaneSpheres::EMPTY;
        s.set(0, [2.0, 0.0, 0.0], 0.99); // 1.0 from the face
        s.set(1, [2.0, 0.0, 0.0], 1.01);
        s.set(2, [0.5, 0.5, 0.5], 0.01); // inside
        s.set(3, [2.0, 2.0, 0.0], 1.40); // corner at sqrt(2)
        s.set(4, [2.0, 2.0, 0.0], 1.42);
        let m = too_close_to_box(&s, &unit_box());
        assert_eq!(&m[..6], &[false, true, true, false, true, false]);
    }

    #[test]
    fn a_turned_box_is_measured_in_its_own_axes() {
        // The box turned 45 degrees about z: its corner points along +x at sqrt(2).
        let c = std::f32::consts::FRAC_1_SQRT_2;
        let b = LaneBox {
            axes: [[c, c, 0.0], [-c, c, 0.0], [0.0, 0.0, 1.0]],
            ..unit_box()
        };
        let mut s = LaneSpheres::EMPTY;
        s.set(0, [1.5, 0.0, 0.0], 0.08); // corner 0.0858 away
        s.set(1, [1.5, 0.0, 0.0], 0.09);
        let m = too_close_to_box(&s, &b);
        assert_eq!(&m[..2], &[false, true]);
    }

    #[test]
    fn spheres_are_too_close_when_their_reaches_overlap() {
        let mut s = LaneSpheres::EMPTY;
        s.set(0, [1.0, 0.0, 0.0], 0.4);
        s.set(1, [1.0, 0.0, 0.0], 0.6);
        let m = too_close_to_point(&s, [0.0; 3], 0.5);
        assert_eq!(&m[..3], &[false, true, false]);
    }
}
