//! Phase 4: the rate sweep. At each rate, a short bare loop and a short run of
//! the daemon under the walking workload; their missed-deadline rates are
//! compared through the smoothed rate `(missed + 1) / (due + 1)`, where due is
//! ticks plus missed, so that a baseline that missed nothing still gives a
//! finite ratio.
use super::baseline_loop::{self, DeadlineCount};
use super::error::BenchError;
use super::workload::{self, WorkloadSpec};
use inchworm_daemon::records::latency::Figure;
use serde::Serialize;

/// The loop is "within" the baseline at a rate when its smoothed missed rate is at most this
/// many times the baseline's.
pub const WITHIN_FACTOR: f64 = 1.2;

/// One rate of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    pub rate_hz: f64,
    pub baseline_ticks: u64,
    pub baseline_missed: u64,
    pub baseline_missed_rate: f64,
    pub loop_ticks: u64,
    pub loop_missed: u64,
    pub loop_missed_rate: f64,
    /// Loop's smoothed missed rate over the baseline's.
    pub smoothed_ratio: f64,
    pub within: bool,
    /// IK calls during the loop's run (0: the run saw no Cartesian phase).
    pub loop_ik_count: u64,
    pub walk: &'static str,
}

impl SweepPoint {
    fn of(
        rate_hz: f64,
        baseline: DeadlineCount,
        looped: DeadlineCount,
        loop_ik_count: u64,
        walk: &'static str,
    ) -> SweepPoint {
        let smoothed_ratio = looped.smoothed_missed_rate() / baseline.smoothed_missed_rate();
        SweepPoint {
            rate_hz,
            baseline_ticks: baseline.ticks,
            baseline_missed: baseline.missed,
            baseline_missed_rate: baseline.missed_rate(),
            loop_ticks: looped.ticks,
            loop_missed: looped.missed,
            loop_missed_rate: looped.missed_rate(),
            smoothed_ratio,
            within: smoothed_ratio <= WITHIN_FACTOR,
            loop_ik_count,
            walk,
        }
    }
}

/// The highest rate whose point is within [`WITHIN_FACTOR`], if any.
pub fn highest_rate_within(points: &[SweepPoint]) -> Option<f64> {
    points
        .iter()
        .filter(|p| p.within)
        .map(|p| p.rate_hz)
        .reduce(f64::max)
}

/// Runs the sweep; `spec_at(rate, n)` gives the workload of point `n`.
pub fn run<'a>(
    rates: &[f64],
    duration: std::time::Duration,
    rt: inchworm_daemon::rt::rt_settings::RtRequest,
    mut spec_at: impl FnMut(f64, usize) -> WorkloadSpec<'a>,
    mut progress: impl FnMut(&SweepPoint),
) -> Result<Vec<SweepPoint>, BenchError> {
    let mut points = Vec::new();
    for (n, &rate) in rates.iter().enumerate() {
        let bare = baseline_loop::run(rate, duration, rt)?;
        let looped = workload::run(&spec_at(rate, n)).map_err(|e| BenchError::Sweep {
            rate,
            source: Box::new(e),
        })?;
        let point = SweepPoint::of(
            rate,
            bare.deadlines,
            looped.deadlines,
            looped.histograms.get(Figure::Ik).len(),
            looped.walk.name(),
        );
        progress(&point);
        points.push(point);
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_baseline_that_missed_nothing_still_gives_a_finite_ratio() {
        let p = SweepPoint::of(
            1000.0,
            DeadlineCount {
                ticks: 999,
                missed: 0,
            },
            DeadlineCount {
                ticks: 999,
                missed: 0,
            },
            0,
            "x",
        );
        assert!(p.smoothed_ratio.is_finite());
        assert!(p.within);
        let q = SweepPoint::of(
            1000.0,
            DeadlineCount {
                ticks: 999,
                missed: 0,
            },
            DeadlineCount {
                ticks: 990,
                missed: 9,
            },
            0,
            "x",
        );
        assert!((q.smoothed_ratio - 10.0).abs() < 1e-9);
        assert!(!q.within);
    }

    #[test]
    fn the_highest_rate_within_is_picked_even_when_a_lower_one_failed() {
        let at = |rate, missed| {
            SweepPoint::of(
                rate,
                DeadlineCount {
                    ticks: 1000,
                    missed: 0,
                },
                DeadlineCount {
                    ticks: 1000,
                    missed,
                },
                0,
                "x",
            )
        };
        let points = [at(1000.0, 5), at(2000.0, 0), at(5000.0, 50)];
        assert_eq!(highest_rate_within(&points), Some(2000.0));
        assert_eq!(highest_rate_within(&points[2..]), None);
    }
}
