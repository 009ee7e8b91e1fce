//! Everything the replay page shows, read from a run's folder
//! (`telemetry.csv`, `*.hgrm`, `summary.json`) and thinned to what a page can
//! carry: plots at most [`MAX_PLOT_POINTS`] points, the animation at [`ANIMATION_HZ`].
use crate::latency_curves::{read_curves, LatencyCurves};
use crate::skeleton::{magnet_state, skeleton};
use crate::timeline::{timeline, Timeline};
use crate::PageError;
use inchworm_kinematics::{ArmModel, World, JOINTS};
use inchworm_recording::{read_ticks, Tick};
use serde::Serialize;
use std::path::Path;

pub const MAX_PLOT_POINTS: usize = 3000;
pub const ANIMATION_HZ: f64 = 50.0;
/// A drawn end 1 farther than this from the recorded one means another arm model (m).
const MODEL_MISMATCH_M: f64 = 0.002;

#[derive(Debug, Clone, Serialize)]
pub struct ReplayData {
    pub folder: String,
    pub ticks: usize,
    pub duration_s: f64,
    pub plots: Plots,
    pub animation: Animation,
    pub timeline: Timeline,
    pub latency: LatencyCurves,
    /// `summary.json` as armd wrote it, when present.
    pub summary: Option<serde_json::Value>,
    /// Things a reader should know (another arm model, a missing file).
    pub warnings: Vec<String>,
    /// Largest distance between the drawn end 1 and the recorded one (m).
    pub end1_mismatch_m: f64,
}

/// Columns for uPlot: `t` then one array per joint.
#[derive(Debug, Clone, Serialize)]
pub struct Plots {
    pub t: Vec<f64>,
    pub q_set: Vec<Vec<f64>>,
    pub q_measured: Vec<Vec<f64>>,
    /// Commanded velocity: the setpoint's change per tick over the tick period (rad/s).
    pub qd_set: Vec<Vec<f64>>,
    /// Setpoint minus measured (rad).
    pub tracking_error: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Animation {
    pub t: Vec<f64>,
    /// One drawn pose per frame (see `skeleton::skeleton`).
    pub poses: Vec<Vec<f64>>,
    /// Magnet state per frame and end (0 off, 1 on, 2 latched).
    pub magnets: Vec<[u8; 2]>,
    pub support_end: Vec<u8>,
    /// Measured joints per frame, for the readout.
    pub q: Vec<[f64; JOINTS]>,
}

fn round(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (x * s).round() / s
}

impl ReplayData {
    pub fn read(dir: &Path, model: &ArmModel, world: &World) -> Result<ReplayData, PageError> {
        let ticks = read_ticks(&dir.join("telemetry.csv"))?;
        let mut warnings = Vec::new();
        let summary_path = dir.join("summary.json");
        let summary = match std::fs::read_to_string(&summary_path) {
            Ok(text) => serde_json::from_str(&text).ok(),
            Err(_) => {
                warnings.push(format!("{} is missing", summary_path.display()));
                None
            }
        };
        let latency = read_curves(dir)?;
        if latency.series.is_empty() {
            warnings.push(format!(
                "no latency histograms (*.hgrm) in {}",
                dir.display()
            ));
        }
        let period = period_s(&ticks);
        let plots = plots(&ticks, period);
        let (animation, end1_mismatch_m) = animation(&ticks, model, period);
        if end1_mismatch_m > MODEL_MISMATCH_M {
            warnings.push(format!(
                "the drawn end 1 is up to {:.1} mm from the recorded one: this run was not made with arm `{}` (give the run's arm with --arm)",
                end1_mismatch_m * 1e3,
                model.name
            ));
        }
        let first = ticks.first().map_or(0.0, |t| t.t_s);
        let last = ticks.last().map_or(0.0, |t| t.t_s);
        Ok(ReplayData {
            folder: dir.display().to_string(),
            ticks: ticks.len(),
            duration_s: last - first,
            plots,
            animation,
            timeline: timeline(&ticks, world),
            latency,
            summary,
            warnings,
            end1_mismatch_m,
        })
    }
}

/// The nominal tick period from the trajectory clock.
fn period_s(ticks: &[Tick]) -> f64 {
    match ticks {
        [a, b, ..] if b.t_s > a.t_s => b.t_s - a.t_s,
        _ => 1e-3,
    }
}

fn plots(ticks: &[Tick], period: f64) -> Plots {
    let stride = ticks.len().div_ceil(MAX_PLOT_POINTS).max(1);
    let picked: Vec<usize> = (0..ticks.len()).step_by(stride).collect();
    let per_joint = |f: &dyn Fn(usize, usize) -> f64| -> Vec<Vec<f64>> {
        (0..JOINTS)
            .map(|j| picked.iter().map(|&i| f(i, j)).collect())
            .collect()
    };
    Plots {
        t: picked.iter().map(|&i| round(ticks[i].t_s, 4)).collect(),
        q_set: per_joint(&|i, j| round(ticks[i].q_set[j], 5)),
        q_measured: per_joint(&|i, j| round(ticks[i].q_measured[j], 5)),
        qd_set: per_joint(&|i, j| {
            let prev = &ticks[i.saturating_sub(1)];
            round((ticks[i].q_set[j] - prev.q_set[j]) / period, 4)
        }),
        tracking_error: per_joint(&|i, j| round(ticks[i].q_set[j] - ticks[i].q_measured[j], 7)),
    }
}

fn animation(ticks: &[Tick], model: &ArmModel, period: f64) -> (Animation, f64) {
    let stride = ((1.0 / ANIMATION_HZ) / period).round().max(1.0) as usize;
    let mut picked: Vec<usize> = (0..ticks.len()).step_by(stride).collect();
    if picked.last() != Some(&(ticks.len() - 1)) {
        picked.push(ticks.len() - 1);
    }
    let mut mismatch: f64 = 0.0;
    let mut a = Animation {
        t: Vec::with_capacity(picked.len()),
        poses: Vec::with_capacity(picked.len()),
        magnets: Vec::with_capacity(picked.len()),
        support_end: Vec::with_capacity(picked.len()),
        q: Vec::with_capacity(picked.len()),
    };
    for &i in &picked {
        let t = &ticks[i];
        let root = t.frame0();
        let pose = skeleton(model, &root, &t.q_measured);
        let tip = &pose[14 * 3..15 * 3];
        let d = (0..3)
            .map(|k| (tip[k] - t.end_position[1][k]).powi(2))
            .sum::<f64>()
            .sqrt();
        mismatch = mismatch.max(d);
        a.t.push(round(t.t_s, 4));
        a.poses.push(pose);
        a.magnets
            .push([0, 1].map(|e| magnet_state(t.magnet_on[e], t.latched[e]) as u8));
        a.support_end.push(t.support_end);
        a.q.push(t.q_measured.map(|v| round(v, 5)));
    }
    (a, mismatch)
}
