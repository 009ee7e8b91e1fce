//! The rows of the report: each figure's percentiles and, for a measured
//! figure, the ratio of each percentile to its baseline's.
use hdrhistogram::Histogram;
use inchworm_daemon::records::latency::Summary;

/// The percentiles every row shows, in this order.
pub const PERCENTILES: [&str; 5] = ["p50", "p90", "p99", "p99.9", "max"];

/// What a measured figure is compared with.
#[derive(Debug, Clone, PartialEq)]
pub enum Against {
    /// Another row (a baseline measured in the same run), by name.
    Row(String),
    /// The loop period: the ratio is the fraction of the period used.
    Period { period_us: f64 },
}

impl Against {
    pub fn describe(&self) -> String {
        match self {
            Against::Row(name) => name.clone(),
            Against::Period { period_us } => format!("period {period_us:.0} us"),
        }
    }
}

/// One row of the report.
pub struct FigureRow {
    pub name: String,
    /// What was measured, for people.
    pub what: &'static str,
    /// `None` for a baseline row.
    pub against: Option<Against>,
    pub histogram: Histogram<u64>,
    pub summary: Summary,
    /// Per [`PERCENTILES`]; `None` for a baseline row, for an empty row (for example no IK
    /// call in a short run), or where the baseline's value is zero (an empty baseline).
    pub ratios: [Option<f64>; 5],
}

impl FigureRow {
    pub fn is_baseline(&self) -> bool {
        self.against.is_none()
    }
}

/// p50, p90, p99, p99.9, max in microseconds.
pub fn percentiles(s: &Summary) -> [f64; 5] {
    [s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us]
}

fn ratio(value: f64, baseline: f64) -> Option<f64> {
    let r = value / baseline;
    (baseline > 0.0 && r.is_finite()).then_some(r)
}

/// The rows, in report order.
#[derive(Default)]
pub struct FigureSet {
    pub rows: Vec<FigureRow>,
}

impl FigureSet {
    pub fn baseline(&mut self, name: &str, what: &'static str, histogram: &Histogram<u64>) {
        self.rows.push(FigureRow {
            name: name.to_string(),
            what,
            against: None,
            summary: Summary::of(histogram),
            histogram: histogram.clone(),
            ratios: [None; 5],
        });
    }

    /// A measured row; `against` must name a row added before (or be the period).
    pub fn measured(
        &mut self,
        name: &str,
        what: &'static str,
        histogram: &Histogram<u64>,
        against: Against,
    ) {
        let summary = Summary::of(histogram);
        let base = match &against {
            Against::Row(other) => self
                .get(other)
                .map(|r| percentiles(&r.summary))
                .unwrap_or([0.0; 5]),
            Against::Period { period_us } => [*period_us; 5],
        };
        let values = percentiles(&summary);
        let ratios = if summary.count == 0 {
            [None; 5]
        } else {
            std::array::from_fn(|i| ratio(values[i], base[i]))
        };
        self.rows.push(FigureRow {
            name: name.to_string(),
            what,
            against: Some(against),
            histogram: histogram.clone(),
            summary,
            ratios,
        });
    }

    pub fn get(&self, name: &str) -> Option<&FigureRow> {
        self.rows.iter().find(|r| r.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn histogram(values: &[u64]) -> Histogram<u64> {
        let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).unwrap();
        for v in values {
            h.record(*v).unwrap();
        }
        h
    }

    #[test]
    fn ratios_divide_each_percentile_by_the_baselines() {
        let mut set = FigureSet::default();
        set.baseline("bare", "b", &histogram(&[10_000; 10]));
        set.measured(
            "loop",
            "l",
            &histogram(&[20_000; 10]),
            Against::Row("bare".into()),
        );
        let r = set.get("loop").unwrap();
        for x in r.ratios {
            assert!((x.unwrap() - 2.0).abs() < 0.01, "{x:?}");
        }
        assert!(set.get("bare").unwrap().ratios.iter().all(Option::is_none));
    }

    #[test]
    fn an_empty_baseline_gives_no_ratio_instead_of_infinity() {
        let mut set = FigureSet::default();
        set.baseline("bare", "b", &histogram(&[]));
        set.measured(
            "loop",
            "l",
            &histogram(&[5_000]),
            Against::Row("bare".into()),
        );
        assert!(set.get("loop").unwrap().ratios.iter().all(Option::is_none));
    }
}
