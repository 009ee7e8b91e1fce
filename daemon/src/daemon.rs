//! The daemon as a whole: the control loop thread, the command thread and the
//! telemetry writer, started together and stopped together.
use crate::command_service::{self, CommandError};
use crate::config::DaemonConfig;
use crate::control_loop::{self, LoopCounters, LoopError, LoopReport};
use crate::handoff::Handoff;
use crate::histogram_files;
use crate::latency::{Figure, Summary};
use crate::telemetry;
use inchworm_protocol::{InstanceOwner, OwnerError, Role};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum DaemonError {
    /// Another daemon holds the instance (or the claim could not be made).
    #[error(transparent)]
    Owner(#[from] OwnerError),
    #[error(transparent)]
    Loop(#[from] LoopError),
    #[error("command thread: {0}")]
    Commands(#[from] CommandError),
    #[error("cannot write to {path}: {source}")]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("a daemon thread panicked: {which}")]
    Panicked { which: &'static str },
}

/// What a run measured, as written to `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct DaemonSummary {
    pub instance: String,
    pub rate_hz: f64,
    pub duration_s: f64,
    #[serde(flatten)]
    pub counters: LoopCounters,
    pub telemetry_rows: u64,
    pub events_dropped: u64,
    pub latency_us: Vec<(String, Summary)>,
    pub realtime: String,
    /// Loop-thread allocations in steady state (`None` without the pooling allocator).
    pub steady_state_allocations: Option<crate::control_loop::SteadyStateAllocations>,
}

pub struct DaemonReport {
    pub loop_report: LoopReport,
    pub summary: DaemonSummary,
    pub out_dir: PathBuf,
    /// `walk.html` (and what it warns about), written from the files above after the loop ended.
    pub page: Result<(PathBuf, Vec<String>), inchworm_walk_page::PageError>,
}

/// Runs the daemon until `shutdown` is set; then decelerates to a hold,
/// writes telemetry and histograms into `config.out_dir`, then the replay
/// page `walk.html` from them, and returns.
///
/// First of all it claims the daemon role of the instance: a second daemon is refused here,
/// before it opens a port or a file.
pub fn run(config: DaemonConfig, shutdown: Arc<AtomicBool>) -> Result<DaemonReport, DaemonError> {
    let _owner = InstanceOwner::claim(&config.instance, Role::Daemon)?;
    std::fs::create_dir_all(&config.out_dir).map_err(|e| output_error(&config.out_dir, e))?;
    let handoff = Arc::new(Handoff::default());
    let (telemetry_tx, telemetry_rx) = telemetry::channel(1 << 16);
    let telemetry_path = config.out_dir.join("telemetry.csv");
    let writer = {
        let path = telemetry_path.clone();
        std::thread::Builder::new()
            .name("armd-telemetry".into())
            .spawn(move || telemetry::write_csv(&path, telemetry_rx))
            .expect("spawn telemetry writer")
    };

    let service = {
        let cfg = config.clone();
        let handoff = handoff.clone();
        let shutdown = shutdown.clone();
        std::thread::Builder::new()
            .name("armd-commands".into())
            .spawn(move || command_service::run(&cfg, &handoff, &shutdown))
            .expect("spawn command thread")
    };

    let started = Instant::now();
    let loop_cfg = config.clone();
    let control = {
        let handoff = handoff.clone();
        let shutdown = shutdown.clone();
        let log = config.log_events;
        std::thread::Builder::new()
            .name("armd-loop".into())
            .spawn(move || {
                let result = control_loop::run(&loop_cfg, &handoff, telemetry_tx, &shutdown);
                handoff.loop_finished.store(true, Ordering::Release);
                if let (true, Ok(r)) = (log, &result) {
                    eprintln!("armd: loop stopped after {} ticks", r.counters.ticks);
                }
                result
            })
            .expect("spawn control loop")
    };

    let loop_result = control.join().map_err(|_| DaemonError::Panicked {
        which: "control loop",
    })?;
    let service_result = service.join().map_err(|_| DaemonError::Panicked {
        which: "command thread",
    })?;
    let telemetry_rows = writer
        .join()
        .map_err(|_| DaemonError::Panicked {
            which: "telemetry writer",
        })?
        .map_err(|e| output_error(&telemetry_path, e))?;
    let loop_report = loop_result?;
    service_result?;

    let duration = started.elapsed();
    for figure in Figure::ALL {
        histogram_files::write_histogram(
            &config.out_dir,
            figure.name(),
            loop_report.histograms.get(figure),
            duration,
        )
        .map_err(|e| output_error(&config.out_dir, e))?;
    }
    let summary = DaemonSummary {
        instance: config.instance.clone(),
        rate_hz: config.rate_hz,
        duration_s: duration.as_secs_f64(),
        counters: loop_report.counters,
        telemetry_rows,
        events_dropped: handoff.events_dropped.load(Ordering::Relaxed),
        latency_us: Figure::ALL
            .iter()
            .map(|f| (f.name().to_string(), loop_report.histograms.summary(*f)))
            .collect(),
        realtime: loop_report.rt.line(),
        steady_state_allocations: loop_report.steady_state_allocations,
    };
    let summary_path = config.out_dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    std::fs::write(&summary_path, json).map_err(|e| output_error(&summary_path, e))?;
    let page = inchworm_walk_page::write_replay_page(&config.out_dir, &config.model, &config.world);
    Ok(DaemonReport {
        loop_report,
        summary,
        out_dir: config.out_dir,
        page,
    })
}

fn output_error(path: &Path, source: std::io::Error) -> DaemonError {
    DaemonError::Output {
        path: path.to_path_buf(),
        source,
    }
}
