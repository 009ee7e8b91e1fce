//! Quintic segments: position, velocity, acceleration fixed at both ends.
//!
//! Sizing: for rest-to-rest segments the peaks are closed-form
//! (`v_peak = 1.875 D / T`, `a_peak = 5.7735 D / T^2`). For other boundary
//! conditions the peaks are found exactly enough (acceleration: roots of the
//! quadratic jerk; velocity: roots of the cubic acceleration, bracketed on a
//! fine grid and bisected) and the duration is found by doubling, then
//! bisection, always ending on a duration that respects the bounds.
use crate::{model::JointLimits, JointVector, JOINTS};

/// Peak velocity of a rest-to-rest quintic of distance D and duration T is `VELOCITY_PEAK * D / T`.
pub const VELOCITY_PEAK: f64 = 1.875;
/// Peak acceleration of a rest-to-rest quintic is `ACCELERATION_PEAK * D / T^2` (10 / sqrt(3)).
pub const ACCELERATION_PEAK: f64 = 5.773_502_691_896_258;

/// Position, velocity, acceleration of all joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    pub q: JointVector,
    pub qd: JointVector,
    pub qdd: JointVector,
}

impl JointState {
    pub fn at_rest(q: JointVector) -> JointState {
        JointState {
            q,
            qd: JointVector::zeros(),
            qdd: JointVector::zeros(),
        }
    }
}

/// A scalar quintic s(t) on [0, duration].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarQuintic {
    pub coefficients: [f64; 6],
    pub duration: f64,
}

impl ScalarQuintic {
    /// Boundary conditions (p, v, a) at t = 0 and t = duration. A duration
    /// that is not positive gives a segment that holds the end state.
    pub fn new(start: [f64; 3], end: [f64; 3], duration: f64) -> ScalarQuintic {
        let [p0, v0, a0] = start;
        let [p1, v1, a1] = end;
        if duration <= 0.0 || !duration.is_finite() {
            return ScalarQuintic {
                coefficients: [p1, v1, a1 / 2.0, 0.0, 0.0, 0.0],
                duration: 0.0,
            };
        }
        let t = duration;
        let (t2, t3) = (t * t, t * t * t);
        let dp = p1 - p0;
        let c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3);
        let c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2)
            / (2.0 * t3 * t);
        let c5 = (12.0 * dp - 6.0 * (v1 + v0) * t + (a1 - a0) * t2) / (2.0 * t3 * t2);
        ScalarQuintic {
            coefficients: [p0, v0, a0 / 2.0, c3, c4, c5],
            duration,
        }
    }
    /// Rest-to-rest time scaling from 0 to 1.
    pub fn time_scaling(duration: f64) -> ScalarQuintic {
        ScalarQuintic::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], duration)
    }
    /// (position, velocity, acceleration) at t, clamped to [0, duration].
    pub fn eval(&self, t: f64) -> [f64; 3] {
        let t = if t.is_nan() {
            0.0
        } else {
            t.clamp(0.0, self.duration)
        };
        let [c0, c1, c2, c3, c4, c5] = self.coefficients;
        let p = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))));
        let v = c1 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)));
        let a = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5));
        [p, v, a]
    }
    /// Largest |velocity| over the segment.
    pub fn peak_velocity(&self) -> f64 {
        let mut peak = self.eval(0.0)[1]
            .abs()
            .max(self.eval(self.duration)[1].abs());
        if self.duration <= 0.0 {
            return peak;
        }
        // Velocity extrema are roots of the acceleration (a cubic).
        const GRID: usize = 64;
        let h = self.duration / GRID as f64;
        let mut t0 = 0.0;
        let mut a_prev = self.eval(0.0)[2];
        for i in 1..=GRID {
            let t1 = h * i as f64;
            let a_next = self.eval(t1)[2];
            peak = peak.max(self.eval(t1)[1].abs());
            if a_prev * a_next < 0.0 {
                let (mut lo, mut hi) = (t0, t1);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if self.eval(mid)[2] * a_prev < 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                peak = peak.max(self.eval(0.5 * (lo + hi))[1].abs());
            }
            t0 = t1;
            a_prev = a_next;
        }
        peak
    }
    /// Largest |acceleration| over the segment (jerk roots are exact).
    pub fn peak_acceleration(&self) -> f64 {
        let mut peak = self.eval(0.0)[2]
            .abs()
            .max(self.eval(self.duration)[2].abs());
        let [_, _, _, c3, c4, c5] = self.coefficients;
        let (qa, qb, qc) = (60.0 * c5, 24.0 * c4, 6.0 * c3);
        let mut check = |t: f64| {
            if t > 0.0 && t < self.duration {
                peak = peak.max(self.eval(t)[2].abs());
            }
        };
        if qa.abs() > 1e-300 {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let s = disc.sqrt();
                check((-qb + s) / (2.0 * qa));
                check((-qb - s) / (2.0 * qa));
            }
        } else if qb.abs() > 1e-300 {
            check(-qc / qb);
        }
        peak
    }
    fn within(&self, max_velocity: f64, max_acceleration: f64) -> bool {
        self.peak_velocity() <= max_velocity * (1.0 + 1e-9)
            && self.peak_acceleration() <= max_acceleration * (1.0 + 1e-9)
    }
}

/// A joint-space quintic, one scalar quintic per joint, common duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointQuintic {
    pub joints: [ScalarQuintic; JOINTS],
    pub duration: f64,
}

/// Smallest duration in `[0, upper]` accepted by `fits`, assuming `fits(upper)`;
/// doubles `guess` first if it does not fit. Always returns a fitting duration
/// (or the largest tried if none fits).
pub(crate) fn shortest_duration(guess: f64, fits: impl Fn(f64) -> bool) -> f64 {
    let mut hi = guess.max(1e-3);
    let mut tries = 0;
    while !fits(hi) {
        hi *= 2.0;
        tries += 1;
        if tries > 40 {
            return hi;
        }
    }
    let mut lo = 0.0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo < 1e-9 * hi {
            break;
        }
    }
    hi
}

impl JointQuintic {
    pub fn with_duration(start: &JointState, end: &JointState, duration: f64) -> JointQuintic {
        let joints = std::array::from_fn(|j| {
            ScalarQuintic::new(
                [start.q[j], start.qd[j], start.qdd[j]],
                [end.q[j], end.qd[j], end.qdd[j]],
                duration,
            )
        });
        JointQuintic {
            joints,
            duration: duration.max(0.0),
        }
    }
    /// The shortest duration that keeps every joint within its velocity and
    /// acceleration limits (scaled by `limit_fraction` in (0, 1]). Two
    /// identical states at rest give a zero-duration segment.
    pub fn shortest(
        start: &JointState,
        end: &JointState,
        limits: &[JointLimits; JOINTS],
        limit_fraction: f64,
    ) -> JointQuintic {
        let fraction = if limit_fraction.is_finite() && limit_fraction > 0.0 {
            limit_fraction.min(1.0)
        } else {
            1.0
        };
        let at_rest = start
            .qd
            .iter()
            .chain(start.qdd.iter())
            .chain(end.qd.iter())
            .chain(end.qdd.iter())
            .all(|v| *v == 0.0);
        let mut guess = 0.0_f64;
        for (j, limit) in limits.iter().enumerate() {
            let distance = (end.q[j] - start.q[j]).abs();
            let v = limit.max_velocity * fraction;
            let a = limit.max_acceleration * fraction;
            guess = guess
                .max(VELOCITY_PEAK * distance / v)
                .max((ACCELERATION_PEAK * distance / a).sqrt());
        }
        if at_rest {
            return JointQuintic::with_duration(start, end, guess);
        }
        let duration = shortest_duration(guess, |t| {
            let segment = JointQuintic::with_duration(start, end, t);
            (0..JOINTS).all(|j| {
                segment.joints[j].within(
                    limits[j].max_velocity * fraction,
                    limits[j].max_acceleration * fraction,
                )
            })
        });
        JointQuintic::with_duration(start, end, duration)
    }
    /// State at t (clamped). No allocation.
    pub fn eval(&self, t: f64) -> JointState {
        let mut state = JointState::at_rest(JointVector::zeros());
        for j in 0..JOINTS {
            let [p, v, a] = self.joints[j].eval(t);
            state.q[j] = p;
            state.qd[j] = v;
            state.qdd[j] = a;
        }
        state
    }
}
