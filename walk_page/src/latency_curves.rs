//! The latency histograms of a run (`<figure>.hgrm`, the percentile
//! distribution armd writes beside the `.hlog`) as percentile curves in the
//! HdrHistogram convention: x is 1/(1-p) on a log scale, y the value.
use crate::PageError;
use serde::Serialize;
use std::path::Path;

/// The figures armd records, in the order the page lists them.
pub use inchworm_protocol::LATENCY_FIGURES as FIGURES;

/// Points of x = 1/(1-p) per decade on the shared axis.
const POINTS_PER_DECADE: u32 = 10;
/// The axis ends at 1/(1-p) = 10^6 (p = 0.999999).
const DECADES: u32 = 6;

/// One percentile distribution: (value in us, percentile) rows, percentile rising.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    pub rows: Vec<(f64, f64)>,
    pub total_count: u64,
}

/// Parses the text of a `.hgrm` file: `Value Percentile TotalCount 1/(1-P)` rows.
pub fn parse_hgrm(text: &str) -> Distribution {
    let mut rows = Vec::new();
    let mut total_count = 0;
    for line in text.lines() {
        let mut fields = line.split_whitespace();
        let (Some(v), Some(p), Some(n)) = (fields.next(), fields.next(), fields.next()) else {
            continue;
        };
        if let (Ok(v), Ok(p), Ok(n)) = (v.parse::<f64>(), p.parse::<f64>(), n.parse::<u64>()) {
            rows.push((v, p));
            total_count = total_count.max(n);
        }
    }
    Distribution { rows, total_count }
}

impl Distribution {
    /// The smallest recorded value at or above percentile `p` (the last row past the end).
    pub fn value_at(&self, p: f64) -> Option<f64> {
        let (last, _) = *self.rows.last()?;
        Some(
            self.rows
                .iter()
                .find(|(_, q)| *q >= p)
                .map_or(last, |(v, _)| *v),
        )
    }
}

/// Curves on one shared x axis; a series is `None` where its count cannot resolve p.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyCurves {
    /// 1/(1-p), from 1 up.
    pub x: Vec<f64>,
    pub series: Vec<Curve>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    pub name: String,
    pub count: u64,
    /// Microseconds.
    pub values: Vec<Option<f64>>,
}

/// Reads every figure's `.hgrm` in `dir`; a missing file leaves its figure out.
pub fn read_curves(dir: &Path) -> Result<LatencyCurves, PageError> {
    let x: Vec<f64> = (0..=DECADES * POINTS_PER_DECADE)
        .map(|k| 10f64.powf(k as f64 / POINTS_PER_DECADE as f64))
        .collect();
    let mut series = Vec::new();
    for name in FIGURES {
        let path = dir.join(format!("{name}.hgrm"));
        if !path.exists() {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| PageError::Read {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        let d = parse_hgrm(&text);
        if d.rows.is_empty() {
            continue;
        }
        series.push(Curve {
            name: name.to_string(),
            count: d.total_count,
            values: curve(&d, &x),
        });
    }
    Ok(LatencyCurves { x, series })
}

/// The values of `d` along `x`; past 1/(1-p) = count the sample says nothing.
fn curve(d: &Distribution, x: &[f64]) -> Vec<Option<f64>> {
    x.iter()
        .map(|&inv| {
            if inv > d.total_count as f64 {
                None
            } else {
                d.value_at(1.0 - 1.0 / inv)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "       Value     Percentile TotalCount 1/(1-Percentile)

      10.000 0.000000000000          1           1.00
      20.000 0.500000000000         50           2.00
      30.000 0.900000000000         90          10.00
      90.000 0.990000000000         99         100.00
     100.000 1.000000000000        100
#[Mean    =       21.000, StdDeviation   =        5.000]
#[Max     =      100.000, Total count    =          100]
";

    #[test]
    fn rows_parse_and_the_header_and_footer_do_not() {
        let d = parse_hgrm(SAMPLE);
        assert_eq!(d.rows.len(), 5);
        assert_eq!(d.total_count, 100);
        assert_eq!(d.rows[2], (30.0, 0.9));
    }

    #[test]
    fn the_curve_steps_up_the_distribution_and_stops_where_the_count_does() {
        let d = parse_hgrm(SAMPLE);
        let x = [1.0, 2.0, 5.0, 10.0, 100.0, 1000.0];
        let c = curve(&d, &x);
        assert_eq!(
            c,
            vec![
                Some(10.0),
                Some(20.0),
                Some(30.0),
                Some(30.0),
                Some(90.0),
                None
            ]
        );
    }
}
