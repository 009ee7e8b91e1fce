//! The daemon as a whole: the control loop thread, the command thread and the
//! telemetry writer, started together and stopped together.
use crate::config::DaemonConfig;
use crate::r#loop::control_loop::{self, LoopCounters, LoopError, LoopReport};
use crate::r#loop::goals_and_state::Handoff;
use crate::records::histogram_files;
use crate::records::latency::{Figure, Summary};
use crate::records::mcap_sink::McapSink;
use crate::records::telemetry;
use crate::service::command_service::{self, CommandError};
use inchworm_protocol::{InstanceOwner, OwnerError, Role};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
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
    #[error(transparent)]
    RunFolder(#[from] crate::records::run_folder::RunFolderError),
    #[error("cannot write to {path}: {source}")]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("run.mcap not written: {0}")]
    Recording(#[from] inchworm_recording::RecordingError),
    #[error("{records} telemetry records not written: {reason}")]
    Unwritten { records: u64, reason: String },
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
    /// Records the disk refused (see `output_fault`).
    pub telemetry_unwritten: u64,
    /// The first write failure, if any.
    pub output_fault: Option<String>,
    pub events_dropped: u64,
    pub latency_us: Vec<(String, Summary)>,
    pub realtime: String,
    /// Loop-thread allocations in steady state (`None` without the pooling allocator).
    pub steady_state_allocations: Option<crate::r#loop::control_loop::SteadyStateAllocations>,
    /// Every end's latches per base: times to latch and hold tests.
    pub latch_trend: Vec<crate::records::latch_trend::LatchTrendEntry>,
}

pub struct DaemonReport {
    pub loop_report: LoopReport,
    pub summary: DaemonSummary,
    pub out_dir: PathBuf,
    /// Records that could not be written (telemetry, histograms, summary): the
    /// run itself went on; the caller reports these after the figures.
    pub output_faults: Vec<DaemonError>,
}

/// Runs the daemon until `shutdown` is set; then decelerates to a hold,
/// writes telemetry, histograms and `run.mcap` into `out_dir`, and returns. The replay page
/// `walk.html` is drawn from these files by a tool (`armctl replay`; `armctl demo` and
/// `bench` write it for their hosted runs).
///
/// First of all it claims the daemon role of the instance: a second daemon is refused here,
/// before it opens a port or a file.
pub fn run(config: DaemonConfig, shutdown: Arc<AtomicBool>) -> Result<DaemonReport, DaemonError> {
    let _owner = InstanceOwner::claim(&config.instance, Role::Daemon)?;
    let out_dir = config.out_dir.create(std::time::SystemTime::now())?;
    let handoff = Arc::new(Handoff::default());
    let mut output_faults = Vec::new();
    let sink = McapSink {
        recording: mcap_recording(&config, &out_dir)
            .map_err(|e| output_faults.push(DaemonError::Recording(e)))
            .ok(),
        handoff: handoff.clone(),
    };
    let threads = Threads::spawn(&config, &handoff, &shutdown, sink, &out_dir);
    let started = threads.started;
    let (loop_report, telemetry_rows, sink) = threads.join()?;

    let duration = started.elapsed();
    if let Some(reason) = handoff.output.first_error() {
        output_faults.push(DaemonError::Unwritten {
            records: handoff.output.unwritten(),
            reason: reason.to_string(),
        });
    }
    write_histograms(&out_dir, &loop_report, duration, &mut output_faults);
    let summary = DaemonSummary {
        instance: config.instance.clone(),
        rate_hz: config.rate_hz,
        duration_s: duration.as_secs_f64(),
        counters: loop_report.counters,
        telemetry_rows,
        telemetry_unwritten: handoff.output.unwritten(),
        output_fault: handoff.output.first_error().map(str::to_string),
        events_dropped: handoff.events_dropped.load(Ordering::Relaxed),
        latency_us: Figure::ALL
            .iter()
            .map(|f| (f.name().to_string(), loop_report.histograms.summary(*f)))
            .collect(),
        realtime: loop_report.rt.line(),
        steady_state_allocations: loop_report.steady_state_allocations,
        latch_trend: loop_report.latch_trend.entries(),
    };
    write_summary(&out_dir, &summary, &mut output_faults);
    if let Some(recording) = sink.recording {
        if let Err(e) = recording.finish(&out_dir) {
            output_faults.push(DaemonError::Recording(e));
        }
    }
    Ok(DaemonReport {
        loop_report,
        summary,
        out_dir,
        output_faults,
    })
}

/// The daemon's three threads, running.
struct Threads {
    writer: JoinHandle<(u64, McapSink)>,
    service: JoinHandle<Result<(), CommandError>>,
    control: JoinHandle<Result<LoopReport, LoopError>>,
    /// When the control loop's thread was started.
    started: Instant,
}

impl Threads {
    /// Starts the telemetry writer (into `out_dir`'s `telemetry.csv` and `sink`), the
    /// command thread, then the control loop.
    fn spawn(
        config: &DaemonConfig,
        handoff: &Arc<Handoff>,
        shutdown: &Arc<AtomicBool>,
        mut sink: McapSink,
        out_dir: &Path,
    ) -> Threads {
        let (telemetry_tx, telemetry_rx) = telemetry::channel(1 << 16);
        let writer = {
            let path = out_dir.join("telemetry.csv");
            let handoff = handoff.clone();
            let bound = config.telemetry_bound;
            std::thread::Builder::new()
                .name("armd-telemetry".into())
                .spawn(move || {
                    let rows = telemetry::write_csv(
                        &path,
                        telemetry_rx,
                        bound,
                        &handoff.output,
                        &mut sink,
                    );
                    (rows, sink)
                })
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
        let control = {
            let loop_cfg = config.clone();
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
        Threads {
            writer,
            service,
            control,
            started,
        }
    }

    /// Waits for all three (the loop, the command thread, the writer, in that order):
    /// the loop's report, the telemetry rows written and the recording's sink.
    fn join(self) -> Result<(LoopReport, u64, McapSink), DaemonError> {
        let loop_result = self.control.join().map_err(|_| DaemonError::Panicked {
            which: "control loop",
        })?;
        let service_result = self.service.join().map_err(|_| DaemonError::Panicked {
            which: "command thread",
        })?;
        let (telemetry_rows, sink) = self.writer.join().map_err(|_| DaemonError::Panicked {
            which: "telemetry writer",
        })?;
        let loop_report = loop_result?;
        service_result?;
        Ok((loop_report, telemetry_rows, sink))
    }
}

/// Each figure's histogram files; a file not written is an output fault.
fn write_histograms(
    out_dir: &Path,
    loop_report: &LoopReport,
    duration: std::time::Duration,
    output_faults: &mut Vec<DaemonError>,
) {
    for figure in Figure::ALL {
        if let Err(e) = histogram_files::write_histogram(
            out_dir,
            figure.name(),
            loop_report.histograms.get(figure),
            duration,
        ) {
            output_faults.push(output_error(&out_dir.join(figure.name()), e));
        }
    }
}

/// `summary.json`, whole or not at all: a full disk leaves no empty summary.
fn write_summary(out_dir: &Path, summary: &DaemonSummary, output_faults: &mut Vec<DaemonError>) {
    let summary_path = out_dir.join("summary.json");
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    if let Err(e) = inchworm_protocol::replace_file(&summary_path, json.as_bytes()) {
        output_faults.push(output_error(&summary_path, e));
    }
}

/// The run's `run.mcap`, bounded as the telemetry is (the same cap).
fn mcap_recording(
    config: &DaemonConfig,
    out_dir: &Path,
) -> Result<inchworm_recording::RunRecording, inchworm_recording::RecordingError> {
    let setup = inchworm_recording::RecordingSetup {
        instance: &config.instance,
        model: &config.model,
        world: &config.world,
        rate_hz: config.rate_hz,
    };
    inchworm_recording::RunRecording::create(
        &out_dir.join(inchworm_recording::RECORDING_FILE),
        &setup,
        inchworm_recording::Clock::live(),
        config
            .telemetry_bound
            .map(|b| b.file_bytes * u64::from(b.files)),
    )
}

fn output_error(path: &Path, source: std::io::Error) -> DaemonError {
    DaemonError::Output {
        path: path.to_path_buf(),
        source,
    }
}
