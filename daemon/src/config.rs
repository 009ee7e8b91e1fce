//! What every armd thread is configured with.
pub mod rate_bound;

use crate::r#loop::supervision::SetupFingerprints;
use crate::records::stance_record::StanceRecord;
use crate::records::telemetry::TelemetryBound;
use crate::rt::rt_settings::RtRequest;
use inchworm_kinematics::{ArmModel, World};
use inchworm_planner::tuning::StepTuning;
use std::path::PathBuf;
use std::time::Duration;

/// Telemetry kept on disk per run unless told otherwise (256 MiB).
pub const DEFAULT_TELEMETRY_CAP_BYTES: u64 = 256 << 20;

/// Where a run's records go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutDir {
    /// This folder, as it is (a hosted demo or bench names its own).
    Exactly(PathBuf),
    /// A new run folder under this one (`run_folder::create`), made only once the
    /// daemon owns its instance: a refused daemon writes nothing.
    NewRunUnder(PathBuf),
}

impl OutDir {
    /// Makes the folder (a new run folder, or the given one) and returns its path.
    pub fn create(
        &self,
        start: std::time::SystemTime,
    ) -> Result<PathBuf, crate::records::run_folder::RunFolderError> {
        match self {
            OutDir::Exactly(dir) => {
                std::fs::create_dir_all(dir)
                    .map(|()| dir.clone())
                    .map_err(
                        |source| crate::records::run_folder::RunFolderError::Create {
                            path: dir.clone(),
                            source,
                        },
                    )
            }
            OutDir::NewRunUnder(parent) => crate::records::run_folder::create(parent, start),
        }
    }
}

#[derive(Debug, Clone)]
pub struct DaemonConfig {
    pub instance: String,
    pub model: ArmModel,
    pub world: World,
    pub tuning: StepTuning,
    pub rate_hz: f64,
    pub rt: RtRequest,
    /// Where telemetry and histograms go.
    pub out_dir: OutDir,
    /// How much telemetry is kept (`None`: no bound).
    pub telemetry_bound: Option<TelemetryBound>,
    pub startup_timeout: Duration,
    /// Feedback older than this means the backend is lost: a goal stops, goals are refused (s).
    pub feedback_timeout_s: f64,
    /// Print goal, latch and fault events (and the real-time line) to stderr.
    pub log_events: bool,
    /// The stance an earlier daemon of this instance recorded (`stance_record`), read
    /// before the loop starts; used only if the backend is the one it was recorded with.
    pub remembered_stance: Option<StanceRecord>,
    /// Keep `stance_record` up to date for a daemon that replaces this one.
    pub record_stance: bool,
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
            out_dir: OutDir::NewRunUnder(PathBuf::from("out").join(instance)),
            telemetry_bound: TelemetryBound::from_cap(Some(DEFAULT_TELEMETRY_CAP_BYTES)),
            startup_timeout: Duration::from_secs(10),
            feedback_timeout_s: 0.5,
            log_events: true,
            incarnation: inchworm_protocol::new_incarnation_id(),
            remembered_stance: None,
            record_stance: false,
        }
    }

    /// The fingerprints of the arm and world, sent in every setpoint and compared with the
    /// backend's.
    pub fn fingerprints(&self) -> SetupFingerprints {
        SetupFingerprints::of(&self.model, &self.world)
    }
}
