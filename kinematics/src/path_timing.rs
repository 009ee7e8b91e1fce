//! A time scaling s(t) in [0, 1] along a path, from rest to rest, under a
//! speed limit and an acceleration limit that vary along the path: the
//! time-optimal profile on a fixed grid of path knots (a forward pass under
//! the acceleration limit, a backward pass for the braking, both clipped to
//! the speed limit), constant path acceleration between knots. Fixed size, so
//! it crosses to the control loop and is evaluated there without allocation.
use thiserror::Error;

/// Knots of the grid along the path, s = k / (TIMING_KNOTS - 1).
pub const TIMING_KNOTS: usize = 33;
/// Intervals between the knots.
pub const TIMING_INTERVALS: usize = TIMING_KNOTS - 1;

#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TimingError {
    #[error("the path cannot be moved along at {s:.3} of its length (speed limit {speed_limit:.3e} per s)")]
    Stalled { s: f64, speed_limit: f64 },
    #[error("a path limit is not a number at {s:.3} of its length")]
    NotFinite { s: f64 },
}

/// Rest-to-rest time scaling over the knot grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathTiming {
    /// Time at each knot (s); `times[0] == 0`.
    times: [f64; TIMING_KNOTS],
    /// Path speed ds/dt at each knot (1/s); zero at both ends.
    speeds: [f64; TIMING_KNOTS],
}

impl PathTiming {
    /// A zero-length timing: the path is at its end at once.
    pub fn instant() -> PathTiming {
        PathTiming {
            times: [0.0; TIMING_KNOTS],
            speeds: [0.0; TIMING_KNOTS],
        }
    }

    /// The fastest profile with |ds/dt| <= `speed_limit[k]` at every knot and
    /// |d2s/dt2| <= `acceleration_limit[k]` over interval k. Infinite limits
    /// are allowed; a path with no finite limit anywhere is `instant`.
    pub fn fastest(
        speed_limit: &[f64; TIMING_KNOTS],
        acceleration_limit: &[f64; TIMING_INTERVALS],
    ) -> Result<PathTiming, TimingError> {
        let ds = 1.0 / TIMING_INTERVALS as f64;
        for (k, v) in speed_limit.iter().enumerate() {
            if v.is_nan() || *v < 0.0 {
                return Err(TimingError::NotFinite { s: k as f64 * ds });
            }
        }
        for (k, a) in acceleration_limit.iter().enumerate() {
            if a.is_nan() || *a <= 0.0 {
                return Err(TimingError::NotFinite { s: k as f64 * ds });
            }
        }
        if acceleration_limit.iter().all(|a| a.is_infinite()) {
            return Ok(PathTiming::instant());
        }
        let mut v = [0.0; TIMING_KNOTS];
        for k in 0..TIMING_INTERVALS {
            let reachable = (v[k] * v[k] + 2.0 * acceleration_limit[k] * ds).sqrt();
            v[k + 1] = reachable.min(speed_limit[k + 1]);
        }
        v[TIMING_INTERVALS] = 0.0;
        for k in (0..TIMING_INTERVALS).rev() {
            let brakeable = (v[k + 1] * v[k + 1] + 2.0 * acceleration_limit[k] * ds).sqrt();
            v[k] = v[k].min(brakeable);
        }
        let mut times = [0.0; TIMING_KNOTS];
        for k in 0..TIMING_INTERVALS {
            let mean = 0.5 * (v[k] + v[k + 1]);
            if mean <= 0.0 || !mean.is_finite() {
                let at = if v[k] <= 0.0 && k > 0 { k } else { k + 1 };
                return Err(TimingError::Stalled {
                    s: at as f64 * ds,
                    speed_limit: speed_limit[at],
                });
            }
            times[k + 1] = times[k] + ds / mean;
        }
        Ok(PathTiming { times, speeds: v })
    }

    /// Total time (s).
    pub fn duration(&self) -> f64 {
        self.times[TIMING_INTERVALS]
    }

    /// The same profile run backwards: s' = 1 - s(T - t).
    pub fn reversed(&self) -> PathTiming {
        let total = self.duration();
        let mut times = [0.0; TIMING_KNOTS];
        let mut speeds = [0.0; TIMING_KNOTS];
        for k in 0..TIMING_KNOTS {
            times[k] = total - self.times[TIMING_INTERVALS - k];
            speeds[k] = self.speeds[TIMING_INTERVALS - k];
        }
        PathTiming { times, speeds }
    }

    /// [s, ds/dt, d2s/dt2] at time t (clamped to the profile). No allocation.
    pub fn eval(&self, t: f64) -> [f64; 3] {
        let total = self.duration();
        if total <= 0.0 || t >= total {
            return [1.0, 0.0, 0.0];
        }
        if t <= 0.0 {
            return [0.0, 0.0, 0.0];
        }
        // The interval holding t: the last knot at or before it.
        let k = self.times[1..]
            .partition_point(|&knot| knot <= t)
            .min(TIMING_INTERVALS - 1);
        let ds = 1.0 / TIMING_INTERVALS as f64;
        let (v0, v1) = (self.speeds[k], self.speeds[k + 1]);
        let a = (v1 * v1 - v0 * v0) / (2.0 * ds);
        let tau = t - self.times[k];
        let s = k as f64 * ds + v0 * tau + 0.5 * a * tau * tau;
        [s.clamp(0.0, 1.0), v0 + a * tau, a]
    }

    /// Largest path speed of the profile (1/s).
    pub fn peak_speed(&self) -> f64 {
        self.speeds.iter().copied().fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(timing: &PathTiming, dt: f64) -> Vec<[f64; 3]> {
        let steps = (timing.duration() / dt).ceil() as usize;
        (0..=steps).map(|i| timing.eval(i as f64 * dt)).collect()
    }

    #[test]
    fn a_slow_stretch_is_crossed_slowly_and_the_rest_at_the_limits() {
        let mut speed = [2.0; TIMING_KNOTS];
        for v in &mut speed[12..20] {
            *v = 0.2;
        }
        let acceleration = [4.0; TIMING_INTERVALS];
        let timing = PathTiming::fastest(&speed, &acceleration).unwrap();
        let samples = run(&timing, 1e-3);
        let ds = 1.0 / TIMING_INTERVALS as f64;
        let mut previous = [0.0, 0.0, 0.0];
        for s in &samples {
            assert!(s[0] >= previous[0] - 1e-12, "s goes forward");
            let knot = ((s[0] / ds).floor() as usize).min(TIMING_INTERVALS);
            let bound = speed[knot].max(speed[(knot + 1).min(TIMING_INTERVALS)]);
            assert!(
                s[1] <= bound + 1e-9,
                "speed {} over {bound} at s {}",
                s[1],
                s[0]
            );
            assert!(s[2].abs() <= 4.0 + 1e-9);
            previous = *s;
        }
        assert_eq!(samples.last().unwrap()[0], 1.0);
        // Inside the slow stretch the speed is its limit; outside it gets faster.
        let mid = samples.iter().find(|s| s[0] > 15.5 * ds).unwrap();
        assert!((mid[1] - 0.2).abs() < 1e-9, "{mid:?}");
        assert!(timing.peak_speed() > 1.0);
        // Uniformly slow would take 1 / 0.2 = 5 s; the profile takes far less.
        assert!(timing.duration() < 2.5, "{}", timing.duration());
    }

    #[test]
    fn the_reversed_profile_retraces_the_path() {
        let speed: [f64; TIMING_KNOTS] = std::array::from_fn(|k| 0.5 + k as f64 * 0.05);
        let acceleration = [1.5; TIMING_INTERVALS];
        let timing = PathTiming::fastest(&speed, &acceleration).unwrap();
        let back = timing.reversed();
        assert_eq!(back.duration(), timing.duration());
        for i in 0..=100 {
            let t = timing.duration() * i as f64 / 100.0;
            let forward = timing.eval(t)[0];
            let backward = back.eval(timing.duration() - t)[0];
            assert!(
                (forward - (1.0 - backward)).abs() < 1e-9,
                "{forward} {backward}"
            );
        }
    }

    #[test]
    fn a_zero_speed_limit_over_an_interval_stalls_the_path() {
        let mut speed = [1.0; TIMING_KNOTS];
        speed[10] = 0.0;
        speed[11] = 0.0;
        let err = PathTiming::fastest(&speed, &[1.0; TIMING_INTERVALS]).unwrap_err();
        assert!(
            matches!(err, TimingError::Stalled { s, .. } if (s - 10.0 / 32.0).abs() < 1e-12),
            "{err:?}"
        );
    }

    #[test]
    fn no_finite_limit_is_an_instant_path() {
        let timing = PathTiming::fastest(
            &[f64::INFINITY; TIMING_KNOTS],
            &[f64::INFINITY; TIMING_INTERVALS],
        )
        .unwrap();
        assert_eq!(timing.duration(), 0.0);
        assert_eq!(timing.eval(0.0), [1.0, 0.0, 0.0]);
    }
}
