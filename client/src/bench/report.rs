//! Everything one bench run measured, as the table and the JSON show it.
use super::aims::Aim;
use super::baseline_loop::DeadlineCount;
use super::figures::FigureSet;
use super::sweep::SweepPoint;
use std::path::PathBuf;

/// A workload run, described.
pub struct WorkloadInfo {
    pub wait_mode: &'static str,
    pub walk: &'static str,
    pub steps_succeeded: u32,
    pub restarts: u32,
    pub duration_s: f64,
    pub deadlines: DeadlineCount,
}

pub struct BenchReport {
    pub instance: String,
    /// The simulator every phase drove.
    pub backend: String,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub realtime: String,
    pub figures: FigureSet,
    pub baseline_deadlines: DeadlineCount,
    pub workloads: Vec<WorkloadInfo>,
    pub sweep_duration_s: f64,
    pub sweep: Vec<SweepPoint>,
    pub highest_rate_within: Option<f64>,
    pub aims: Vec<Aim>,
    pub out_dir: PathBuf,
    pub files: Vec<PathBuf>,
}

/// How round trips are compared, said once for the table and the JSON.
pub const ROUND_TRIP_BASELINE: &str =
    "round trip is compared with a bare iceoryx2 ping-pong (setpoint-sized ping, feedback-sized answer) measured the same way";
/// How the sweep compares missed-deadline rates.
pub const SWEEP_SMOOTHING: &str =
    "missed rate = missed / (ticks + missed); compared as smoothed (missed + 1) / (ticks + missed + 1), loop over baseline, so a baseline with no miss still gives a finite ratio";
