//! Tracking error of a run, from its `telemetry.csv`: per joint, the gap
//! between the measured joint and its setpoint on every row; at every
//! capture (a row where an end becomes latched), how far the end was from
//! the base it latched on, in position and in angle. As percentiles.
use inchworm_kinematics::World;
use serde::Serialize;
use std::path::Path;

/// Percentiles of one quantity (its unit in the field's name where used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub count: usize,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `values` (NaN-free); all zero when empty.
    pub fn of(mut values: Vec<f64>) -> Percentiles {
        values.sort_by(f64::total_cmp);
        let at = |p: f64| {
            if values.is_empty() {
                return 0.0;
            }
            let rank = (p * values.len() as f64).ceil() as usize;
            values[rank.clamp(1, values.len()) - 1]
        };
        Percentiles {
            count: values.len(),
            p50: at(0.50),
            p90: at(0.90),
            p99: at(0.99),
            max: at(1.0),
        }
    }
}

/// The run's tracking error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackingReport {
    /// |measured - setpoint| per joint over every row (rad), joint 1 first.
    pub joint_rad: Vec<Percentiles>,
    /// Distance of the latching end from its base at capture (m).
    pub capture_position_m: Percentiles,
    /// Angle between the latching end's axis and its base's axis at capture (rad).
    pub capture_angle_rad: Percentiles,
}

/// Why the telemetry could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TrackingReadError {
    #[error("cannot read {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{path}: no column `{column}` in the header")]
    MissingColumn { path: String, column: String },
    #[error("{path}: row {row}, column `{column}`: `{value}` is not a number")]
    NotANumber {
        path: String,
        row: usize,
        column: String,
        value: String,
    },
}

/// Reads `path` (a daemon's `telemetry.csv`) and measures it against `world`.
pub fn read(path: &Path, world: &World) -> Result<TrackingReport, TrackingReadError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| TrackingReadError::Read {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| TrackingReadError::MissingColumn {
                path: shown.clone(),
                column: name.to_string(),
            })
    };
    let names: Vec<String> = (1..=7)
        .flat_map(|j| [format!("q_set_{j}"), format!("q_meas_{j}")])
        .chain((0..2).flat_map(|e| {
            ["x", "y", "z", "ax", "ay", "az"]
                .map(|c| format!("end{e}_{c}"))
                .into_iter()
                .chain([format!("latched{e}")])
        }))
        .collect();
    let index: Vec<usize> = names.iter().map(|n| column(n)).collect::<Result<_, _>>()?;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (n, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() < header.len() {
            // A last row cut short (the writer stopped mid-row): not a row.
            continue;
        }
        let row = index
            .iter()
            .zip(&names)
            .map(|(&i, name)| {
                cells[i]
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| TrackingReadError::NotANumber {
                        path: shown.clone(),
                        row: n + 1,
                        column: name.clone(),
                        value: cells[i].to_string(),
                    })
            })
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push(row);
    }
    Ok(measure(&rows, world))
}

/// Column offsets in a row as [`read`] builds it.
const JOINT_COLUMNS: usize = 14;
const END_COLUMNS: usize = 7;

fn measure(rows: &[Vec<f64>], world: &World) -> TrackingReport {
    let joint_rad = (0..7)
        .map(|j| {
            Percentiles::of(
                rows.iter()
                    .map(|r| (r[2 * j + 1] - r[2 * j]).abs())
                    .filter(|v| v.is_finite())
                    .collect(),
            )
        })
        .collect();
    let mut positions = Vec::new();
    let mut angles = Vec::new();
    for pair in rows.windows(2) {
        for e in 0..2 {
            let at = JOINT_COLUMNS + e * END_COLUMNS;
            let latched = |r: &[f64]| r[at + 6] > 0.5;
            if latched(&pair[0]) || !latched(&pair[1]) {
                continue;
            }
            let r = &pair[1];
            let p = nalgebra::Point3::new(r[at], r[at + 1], r[at + 2]);
            let axis = nalgebra::Vector3::new(r[at + 3], r[at + 4], r[at + 5]);
            let nearest = world
                .bases
                .iter()
                .min_by(|a, b| (a.position - p).norm().total_cmp(&(b.position - p).norm()));
            if let Some(base) = nearest {
                positions.push((base.position - p).norm());
                let cos = axis.normalize().dot(&base.axis).clamp(-1.0, 1.0);
                angles.push(cos.acos());
            }
        }
    }
    TrackingReport {
        joint_rad,
        capture_position_m: Percentiles::of(positions),
        capture_angle_rad: Percentiles::of(angles),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let p = Percentiles::of((1..=100).map(f64::from).collect());
        assert_eq!(
            (p.count, p.p50, p.p90, p.p99, p.max),
            (100, 50.0, 90.0, 99.0, 100.0)
        );
        assert_eq!(Percentiles::of(vec![]).max, 0.0);
    }

    #[test]
    fn gaps_per_joint_and_the_pose_at_capture() {
        let world = World::preset("default").expect("default world");
        let base = &world.bases[1];
        let row = |gap: f64, latched1: f64, offset: f64| {
            let mut r = Vec::new();
            for j in 0..7 {
                r.push(0.1 * j as f64);
                r.push(0.1 * j as f64 + if j == 2 { gap } else { 0.0 });
            }
            r.extend([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0]);
            r.extend([
                base.position.x + offset,
                base.position.y,
                base.position.z,
                base.axis.x,
                base.axis.y,
                base.axis.z,
                latched1,
            ]);
            r
        };
        let rows = vec![
            row(0.01, 0.0, 0.003),
            row(-0.03, 1.0, 0.002),
            row(0.0, 1.0, 0.0),
        ];
        let report = measure(&rows, &world);
        assert_eq!(report.joint_rad[2].max, 0.03);
        assert_eq!(report.joint_rad[0].max, 0.0);
        assert_eq!(report.capture_position_m.count, 1, "one capture");
        assert!((report.capture_position_m.max - 0.002).abs() < 1e-12);
        assert!(report.capture_angle_rad.max < 1e-6);
    }
}
