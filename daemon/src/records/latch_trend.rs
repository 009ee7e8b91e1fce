//! Latch health over a run, per end and base, for `summary.json` (issue 16: the trend
//! NASA kept of Canadarm2's latches). The loop feeds it the step machine's newest latch
//! per end every tick; it counts each new latch and each hold test's end in rows made
//! at start (one per end and base), so the loop never allocates here.
use inchworm_kinematics::World;
use inchworm_protocol::{HoldTestResult, LatchHealth};
use serde::Serialize;

/// The sums of one end on one base.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Row {
    latches: u32,
    time_to_latch_sum_s: f64,
    time_to_latch_max_s: f64,
    passed: u32,
    failed: u32,
    force_sum_n: f64,
    force_max_n: f64,
    pull_sum_m: f64,
    coil_sum_ma: f64,
    /// The lowest coil current at a latch or in a hold test (mA; +inf before any).
    coil_min_ma: f64,
}

impl Default for Row {
    fn default() -> Row {
        Row {
            latches: 0,
            time_to_latch_sum_s: 0.0,
            time_to_latch_max_s: 0.0,
            passed: 0,
            failed: 0,
            force_sum_n: 0.0,
            force_max_n: 0.0,
            pull_sum_m: 0.0,
            coil_sum_ma: 0.0,
            coil_min_ma: f64::INFINITY,
        }
    }
}

/// Every end's latches on every base over a run.
#[derive(Debug, Clone)]
pub struct LatchTrend {
    base_names: Vec<String>,
    /// `rows[end * bases + base]`.
    rows: Vec<Row>,
    /// The newest latch per end as last seen.
    seen: [LatchHealth; 2],
}

/// One row of `summary.json`'s `latch_trend`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatchTrendEntry {
    pub end: usize,
    pub base: String,
    pub latches: u32,
    pub time_to_latch_s_mean: f64,
    pub time_to_latch_s_max: f64,
    pub hold_tests_passed: u32,
    pub hold_tests_failed: u32,
    /// Over the hold tests that ended: the largest load the efforts told (N) and the pull (m).
    pub hold_force_n_mean: f64,
    pub hold_force_n_max: f64,
    pub hold_pull_m_mean: f64,
    /// The coil current at the latches (mA; 0 from a backend with no current sense),
    /// and the lowest seen at a latch or during a hold test.
    pub coil_current_ma_mean: f64,
    pub coil_current_ma_min: f64,
}

impl LatchTrend {
    /// Rows for both ends on every base of `world`.
    pub fn new(world: &World) -> LatchTrend {
        let base_names: Vec<String> = world.bases.iter().map(|b| b.name.clone()).collect();
        LatchTrend {
            rows: vec![Row::default(); 2 * base_names.len()],
            base_names,
            seen: [LatchHealth::none(); 2],
        }
    }

    /// Takes the newest latch per end; counts what is new since the last call. No allocation.
    pub fn observe(&mut self, health: &[LatchHealth; 2]) {
        let bases = self.base_names.len();
        for (end, (now, before)) in health.iter().zip(self.seen.iter()).enumerate() {
            let Some(row) = usize::try_from(now.base)
                .ok()
                .filter(|b| *b < bases)
                .and_then(|b| self.rows.get_mut(end * bases + b))
            else {
                continue;
            };
            let new_latch = now.latches != before.latches;
            if new_latch {
                row.latches += 1;
                row.time_to_latch_sum_s += now.time_to_latch_s;
                row.time_to_latch_max_s = row.time_to_latch_max_s.max(now.time_to_latch_s);
                row.coil_sum_ma += now.coil_current_ma;
                row.coil_min_ma = row.coil_min_ma.min(now.coil_current_ma);
            }
            let tested = now.hold_result != HoldTestResult::None as u8
                && (new_latch || before.hold_result == HoldTestResult::None as u8);
            if tested {
                if now.hold_result == HoldTestResult::Passed as u8 {
                    row.passed += 1;
                } else {
                    row.failed += 1;
                }
                row.force_sum_n += now.hold_force_n;
                row.force_max_n = row.force_max_n.max(now.hold_force_n);
                row.pull_sum_m += now.hold_pull_m;
                row.coil_min_ma = row.coil_min_ma.min(now.hold_coil_min_ma);
            }
        }
        self.seen = *health;
    }

    /// The rows with a latch, end 0's bases first.
    pub fn entries(&self) -> Vec<LatchTrendEntry> {
        let bases = self.base_names.len().max(1);
        let mean = |sum: f64, n: u32| if n == 0 { 0.0 } else { sum / f64::from(n) };
        self.rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.latches > 0)
            .map(|(i, r)| {
                let tests = r.passed + r.failed;
                LatchTrendEntry {
                    end: i / bases,
                    base: self.base_names[i % bases].clone(),
                    latches: r.latches,
                    time_to_latch_s_mean: mean(r.time_to_latch_sum_s, r.latches),
                    time_to_latch_s_max: r.time_to_latch_max_s,
                    hold_tests_passed: r.passed,
                    hold_tests_failed: r.failed,
                    hold_force_n_mean: mean(r.force_sum_n, tests),
                    hold_force_n_max: r.force_max_n,
                    hold_pull_m_mean: mean(r.pull_sum_m, tests),
                    coil_current_ma_mean: mean(r.coil_sum_ma, r.latches),
                    coil_current_ma_min: r.coil_min_ma,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn latch(latches: u32, base: i32, seconds: f64) -> LatchHealth {
        LatchHealth {
            time_to_latch_s: seconds,
            latches,
            base,
            ..LatchHealth::none()
        }
    }

    fn tested(mut h: LatchHealth, result: HoldTestResult, force: f64) -> LatchHealth {
        h.hold_result = result as u8;
        h.hold_force_n = force;
        h.hold_pull_m = 0.004;
        h
    }

    #[test]
    fn each_latch_and_each_hold_test_is_counted_once_per_end_and_base() {
        let world = World::preset("default").unwrap();
        let mut trend = LatchTrend::new(&world);
        let none = LatchHealth::none();
        // End 1 latches on base 1 and passes; the same values seen again count nothing.
        let first = LatchHealth {
            coil_current_ma: 1_500.0,
            hold_coil_min_ma: 1_480.0,
            ..latch(1, 1, 0.02)
        };
        for _ in 0..3 {
            trend.observe(&[none, first]);
        }
        let passed = tested(first, HoldTestResult::Passed, 100.0);
        for _ in 0..3 {
            trend.observe(&[none, passed]);
        }
        // Then on base 1 again, slower, and the test fails.
        let second = LatchHealth {
            coil_current_ma: 600.0,
            hold_coil_min_ma: 590.0,
            ..tested(latch(2, 1, 0.06), HoldTestResult::Failed, 20.0)
        };
        trend.observe(&[none, second]);
        let entries = trend.entries();
        assert_eq!(entries.len(), 1, "{entries:?}");
        let e = &entries[0];
        assert_eq!((e.end, e.base.as_str()), (1, world.bases[1].name.as_str()));
        assert_eq!(e.latches, 2);
        assert!((e.time_to_latch_s_mean - 0.04).abs() < 1e-12);
        assert_eq!(e.time_to_latch_s_max, 0.06);
        assert_eq!((e.hold_tests_passed, e.hold_tests_failed), (1, 1));
        assert!((e.hold_force_n_mean - 60.0).abs() < 1e-12);
        assert_eq!(e.hold_force_n_max, 100.0);
        assert!((e.coil_current_ma_mean - 1_050.0).abs() < 1e-9);
        assert_eq!(e.coil_current_ma_min, 590.0);
    }
}
