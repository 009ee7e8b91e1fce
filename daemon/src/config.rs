//! What every armd thread is configured with.
use crate::rt_settings::RtRequest;
use crate::supervision::SetupFingerprints;
use crate::tuning::StepTuning;
use inchworm_kinematics::{ArmModel, World};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct DaemonConfig {
    pub instance: String,
    pub model: ArmModel,
    pub world: World,
    pub tuning: StepTuning,
    pub rate_hz: f64,
    pub rt: RtRequest,
    /// Where telemetry and histograms go.
    pub out_dir: PathBuf,
    pub startup_timeout: Duration,
    /// Feedback older than this means the backend is lost: a goal stops, goals are refused (s).
    pub feedback_timeout_s: f64,
    /// Print goal, latch and fault events (and the real-time line) to stderr.
    pub log_events: bool,
    /// This daemon's incarnation id (random per start, never 0): in every setpoint and
    /// status, and the top half of every goal id.
    pub incarnation: u64,
}

impl DaemonConfig {
    pub fn new(instance: &str, model: ArmModel, world: World) -> DaemonConfig {
        DaemonConfig {
            instance: instance.to_string(),
            model,
            world,
            tuning: StepTuning::default(),
            rate_hz: 1000.0,
            rt: RtRequest::default(),
            out_dir: PathBuf::from("out").join(instance),
            startup_timeout: Duration::from_secs(10),
            feedback_timeout_s: 0.5,
            log_events: true,
            incarnation: inchworm_protocol::new_incarnation_id(),
        }
    }

    /// The fingerprints of the arm and world, sent in every setpoint and compared with the
    /// backend's.
    pub fn fingerprints(&self) -> SetupFingerprints {
        SetupFingerprints::of(&self.model, &self.world)
    }
}
