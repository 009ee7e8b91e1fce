//! The transfer as the loop runs it: a piecewise-linear joint path (the
//! searched and shortened one, exactly as validated) through up to
//! [`MAX_TRANSFER_SEGMENTS`] segments, each timed rest to rest by the
//! synchronised trapezoid of its path parameter: the fastest profile on
//! that straight segment within every joint's velocity and acceleration
//! limit times the fraction (one joint at its velocity limit, one at its
//! acceleration limit). Written here rather than with `rsruckig`: its
//! multi-joint profiles are time-synchronised but may leave the validated
//! straight segments, and a phase-synchronised rest-to-rest straight
//! segment is this closed form. Fixed size, `Copy`, evaluated without
//! allocation.
use inchworm_kinematics::{JointLimits, JointState, JointVector, JOINTS};

/// Most segments a transfer has.
pub const MAX_TRANSFER_SEGMENTS: usize = 24;

/// The timing of one straight segment: its path parameter `s` runs 0 to 1
/// with acceleration `acceleration` for `ramp` seconds, cruises at
/// `acceleration * ramp`, and brakes for the last `ramp` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Trapezoid {
    duration: f64,
    ramp: f64,
    acceleration: f64,
}

impl Trapezoid {
    const REST: Trapezoid = Trapezoid {
        duration: 0.0,
        ramp: 0.0,
        acceleration: 0.0,
    };

    /// The fastest rest-to-rest timing of the segment `delta` within `fraction` of `limits`.
    fn fastest(delta: &JointVector, limits: &[JointLimits; JOINTS], fraction: f64) -> Trapezoid {
        let mut rate = f64::INFINITY;
        let mut acceleration = f64::INFINITY;
        for (d, l) in delta.iter().zip(limits) {
            let d = d.abs();
            if d > 0.0 {
                rate = rate.min(l.max_velocity * fraction / d);
                acceleration = acceleration.min(l.max_acceleration * fraction / d);
            }
        }
        if !rate.is_finite() {
            return Trapezoid::REST;
        }
        if rate * rate / acceleration >= 1.0 {
            // Never reaches the rate limit: accelerate half way, brake half way.
            let ramp = (1.0 / acceleration).sqrt();
            Trapezoid {
                duration: 2.0 * ramp,
                ramp,
                acceleration,
            }
        } else {
            let ramp = rate / acceleration;
            Trapezoid {
                duration: ramp + 1.0 / rate,
                ramp,
                acceleration,
            }
        }
    }

    /// (s, ds/dt, d2s/dt2) at `t` within the segment.
    fn eval(&self, t: f64) -> [f64; 3] {
        let (a, r, total) = (self.acceleration, self.ramp, self.duration);
        if total <= 0.0 {
            return [1.0, 0.0, 0.0];
        }
        let t = t.clamp(0.0, total);
        if t < r {
            [0.5 * a * t * t, a * t, a]
        } else if t <= total - r {
            [0.5 * a * r * r + a * r * (t - r), a * r, 0.0]
        } else {
            let left = total - t;
            [1.0 - 0.5 * a * left * left, a * left, -a]
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferPath {
    points: [JointVector; MAX_TRANSFER_SEGMENTS + 1],
    timing: [Trapezoid; MAX_TRANSFER_SEGMENTS],
    len: usize,
}

impl TransferPath {
    /// Through `points` in order (2 to `MAX_TRANSFER_SEGMENTS + 1` of them),
    /// straight between them, each segment as fast as `fraction` of the
    /// limits allows, at rest at every point.
    pub fn through(
        points: &[JointVector],
        limits: &[JointLimits; JOINTS],
        fraction: f64,
    ) -> TransferPath {
        assert!(
            (2..=MAX_TRANSFER_SEGMENTS + 1).contains(&points.len()),
            "a transfer has 1 to {MAX_TRANSFER_SEGMENTS} segments"
        );
        let fraction = if fraction.is_finite() && fraction > 0.0 {
            fraction.min(1.0)
        } else {
            1.0
        };
        let mut path = TransferPath {
            points: [points[0]; MAX_TRANSFER_SEGMENTS + 1],
            timing: [Trapezoid::REST; MAX_TRANSFER_SEGMENTS],
            len: points.len() - 1,
        };
        path.points[..points.len()].copy_from_slice(points);
        for (slot, pair) in path.timing.iter_mut().zip(points.windows(2)) {
            *slot = Trapezoid::fastest(&(pair[1] - pair[0]), limits, fraction);
        }
        path
    }

    /// The path's corners, both ends included.
    pub fn waypoints(&self) -> &[JointVector] {
        &self.points[..=self.len]
    }

    /// Straight segments between the waypoints.
    pub fn segment_count(&self) -> usize {
        self.len
    }

    pub fn duration(&self) -> f64 {
        self.timing[..self.len].iter().map(|s| s.duration).sum()
    }

    /// State at `t` (clamped to the path). No allocation.
    pub fn eval(&self, t: f64) -> JointState {
        let mut start = 0.0;
        for (k, timing) in self.timing[..self.len].iter().enumerate() {
            if t < start + timing.duration || k + 1 == self.len {
                let [s, ds, dds] = timing.eval(t - start);
                let (a, b) = (self.points[k], self.points[k + 1]);
                let delta = b - a;
                return JointState {
                    q: a + delta * s,
                    qd: delta * ds,
                    qdd: delta * dds,
                };
            }
            start += timing.duration;
        }
        JointState::at_rest(self.points[self.len])
    }

    /// Joints every `dt` along the path, both ends included.
    pub fn samples(&self, dt: f64) -> impl Iterator<Item = JointVector> + '_ {
        let total = self.duration();
        let n = (total / dt).ceil() as usize;
        (0..=n).map(move |i| self.eval((i as f64 * dt).min(total)).q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::ArmModel;

    fn limits() -> [JointLimits; JOINTS] {
        ArmModel::preset("default").unwrap().limits
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // four vectors indexed by joint
    fn a_path_stays_on_its_segments_within_the_limits_and_ends_at_rest() {
        let l = limits();
        let points = [
            JointVector::zeros(),
            JointVector::from_column_slice(&[1.0, -0.5, 0.2, 0.0, 0.0, 0.0, 2.0]),
            JointVector::from_column_slice(&[1.0, -0.5, 0.2, 0.01, 0.0, 0.0, 2.0]),
            JointVector::from_column_slice(&[-1.0, 0.5, 0.2, 0.3, 0.1, 0.0, 0.0]),
        ];
        let path = TransferPath::through(&points, &l, 0.8);
        assert_eq!(path.segment_count(), 3);
        let dt = 1e-3;
        let mut previous = path.eval(0.0);
        assert_eq!(previous.q, points[0]);
        let n = (path.duration() / dt) as usize;
        let mut at_limit = false;
        for i in 1..=n {
            let s = path.eval(i as f64 * dt);
            for j in 0..JOINTS {
                assert!(s.qd[j].abs() <= 0.8 * l[j].max_velocity * (1.0 + 1e-9));
                assert!(s.qdd[j].abs() <= 0.8 * l[j].max_acceleration * (1.0 + 1e-9));
                at_limit |= s.qd[j].abs() >= 0.8 * l[j].max_velocity * (1.0 - 1e-9);
                // Velocity is the derivative of position (finite difference).
                let fd = (s.q[j] - previous.q[j]) / dt;
                assert!(
                    (fd - 0.5 * (s.qd[j] + previous.qd[j])).abs() < 2e-3,
                    "joint {j} at {i}"
                );
            }
            // On one of the straight segments.
            let on_a_segment = points.windows(2).any(|w| {
                let d = w[1] - w[0];
                let u = ((s.q - w[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
                (w[0] + d * u - s.q).norm() < 1e-9
            });
            assert!(on_a_segment, "off the path at {i}");
            previous = s;
        }
        assert!(
            at_limit,
            "some joint reaches its velocity limit on the long segments"
        );
        let end = path.eval(path.duration() + 1.0);
        assert_eq!(end.q, points[3]);
        assert_eq!(end.qd, JointVector::zeros());
    }

    #[test]
    fn a_segment_is_as_fast_as_its_slowest_joint_allows() {
        let l = limits();
        // Joint 1 moves 2 rad at 0.8 rad/s and 1.6 rad/s^2: 0.5 s ramps, 3.0 s total.
        let b = JointVector::from_column_slice(&[2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let path = TransferPath::through(&[JointVector::zeros(), b], &l, 0.8);
        assert!((path.duration() - 3.0).abs() < 1e-12, "{}", path.duration());
        // A short move never reaches the rate: 2 * sqrt(d / a).
        let c = JointVector::from_column_slice(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let short = TransferPath::through(&[JointVector::zeros(), c], &l, 0.8);
        assert!((short.duration() - 2.0 * (0.1f64 / 1.6).sqrt()).abs() < 1e-12);
        let rest = TransferPath::through(&[c, c], &l, 0.8);
        assert_eq!(rest.duration(), 0.0);
        assert_eq!(rest.eval(0.0).q, c);
    }
}
