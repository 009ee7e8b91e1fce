//! The latency plot: percentile curves (x: "nines", 1 = p90, 2 = p99, 3 =
//! p99.9; y: microseconds, log scale), one panel per comparison, as SVG. Text
//! goes out as SVG `<text>` elements, so no font library is needed.
use super::error::BenchError;
use hdrhistogram::Histogram;
use plotters::prelude::*;
use std::path::Path;

/// One panel: a title and its curves (label, histogram in ns).
pub struct Panel<'a> {
    pub title: &'a str,
    pub curves: Vec<(&'a str, &'a Histogram<u64>)>,
}

const COLOURS: [RGBColor; 6] = [BLACK, RED, BLUE, MAGENTA, GREEN, CYAN];

fn curve(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    let last_nines = (h.len() as f64).log10().max(1.0);
    h.iter_quantiles(5)
        .map(|v| {
            let q = v.quantile_iterated_to();
            let nines = if q < 1.0 {
                (-(1.0 - q).log10()).min(last_nines)
            } else {
                last_nines
            };
            (nines, (v.value_iterated_to() as f64 / 1000.0).max(0.01))
        })
        .collect()
}

/// Writes the panels side by side into `path`.
pub fn write_svg(path: &Path, panels: &[Panel]) -> Result<(), BenchError> {
    let fail = |source| BenchError::Plot {
        path: path.to_path_buf(),
        source,
    };
    let width = 560 * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (width, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(fail)?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let curves: Vec<(&str, Vec<(f64, f64)>)> =
            panel.curves.iter().map(|(l, h)| (*l, curve(h))).collect();
        let points = curves.iter().flat_map(|(_, c)| c.iter());
        let (mut lo, mut hi, mut right) = (f64::MAX, f64::MIN, 1.0f64);
        for &(x, y) in points {
            lo = lo.min(y);
            hi = hi.max(y);
            right = right.max(x);
        }
        if lo > hi {
            (lo, hi) = (1.0, 10.0);
        }
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..right * 1.05, ((lo / 1.5)..(hi * 1.5)).log_scale())
            .map_err(fail)?;
        chart
            .configure_mesh()
            .x_desc("percentile (nines: 1 = p90, 2 = p99, 3 = p99.9)")
            .y_desc("latency (us)")
            .draw()
            .map_err(fail)?;
        for (i, (label, points)) in curves.into_iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(fail)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(fail)?;
    }
    root.present().map_err(fail)?;
    Ok(())
}
