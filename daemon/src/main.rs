//! armd: the Inchworm control daemon.
use clap::Parser;
use inchworm_cli_args::{InstanceArgs, SetupArgs, SetupLoadError, VerboseArgs};
use inchworm_daemon::config::rate_bound;
use inchworm_daemon::records::stance_record;
use inchworm_daemon::records::telemetry::TelemetryBound;
use inchworm_daemon::rt::rt_settings::{self, RtRequest};
use inchworm_daemon::{run, DaemonConfig, OutDir};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Keeps the control loop off the system allocator (see `rt_allocator`).
#[global_allocator]
static ALLOCATOR: inchworm_daemon::rt::rt_allocator::PoolingAllocator =
    inchworm_daemon::rt::rt_allocator::PoolingAllocator;

/// The Inchworm control daemon: a fixed-rate loop that plans and runs steps of
/// the walking arm, publishing setpoints to a backend (armsim) over iceoryx2.
///
/// Start armsim with the same --instance, --arm and --world (armd refuses a backend that runs
/// another arm or world, and a second armd on the instance), then send goals with armctl.
/// armd takes the arm's state (latches, bases, joints) from the backend, so it can be
/// restarted with the arm anywhere: the one thing the backend cannot tell, the roll of an
/// end latched alone about its base axis, comes from the stance record the previous armd of
/// the instance kept in <state folder>/<instance>.stance.json (/run/inchworm for root,
/// $XDG_RUNTIME_DIR/inchworm otherwise; used only while the backend it was made with still
/// runs, refused with the check it fails if it was changed). SIGINT or SIGTERM decelerates to a hold, writes
/// telemetry and histograms into this run's folder under --out, and exits 0 (1 if some
/// records could not be written; the latency figures are printed either way).
#[derive(Debug, Parser)]
#[command(name = "armd", version)]
struct Args {
    #[command(flatten)]
    instance: InstanceArgs,
    #[command(flatten)]
    setup: SetupArgs,
    /// Control rate in Hz, 40 to 20000; a rate the machine cannot hold (over 1 %
    /// of the deadlines missed) is warned about with the measured share.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Parent of the run folders [default: out/<instance>]. Each run writes
    /// telemetry.csv, histograms (*.hlog, *.hgrm) and summary.json into a new
    /// folder <out>/<start time, UTC>/ (never an earlier run's) and points
    /// <out>/latest at it.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Telemetry kept per run, in MiB; 0 keeps everything (no bound). It is
    /// written as telemetry.csv and up to 3 older files of a quarter of the cap
    /// each: when telemetry.csv is full it becomes telemetry.1.csv (older ones
    /// move up) and the oldest is deleted, so the newest records are kept. A row
    /// is about 450 bytes: at 1 kHz, 256 MiB holds about 10 minutes.
    #[arg(long, default_value_t = 256)]
    telemetry_cap_mb: u64,
    /// SCHED_FIFO priority for the loop thread (1-99); 0 keeps the default scheduler.
    #[arg(long, default_value_t = 80)]
    rt_priority: i32,
    /// Pin the loop thread to this CPU (one this process may run on).
    #[arg(long)]
    cpu: Option<usize>,
    /// Do not lock memory (mlockall).
    #[arg(long)]
    no_mlock: bool,
    #[command(flatten)]
    verbose: VerboseArgs,
    /// Seconds to wait for the backend's first feedback (at most 3600); armd
    /// answers `armctl status` (phase waiting-for-backend) meanwhile.
    #[arg(long, default_value_t = 10.0)]
    wait_backend: f64,
}

/// Longest `--wait-backend`: an hour.
const WAIT_BACKEND_MAX_S: f64 = 3600.0;

/// Why armd could not start, or ended with records unwritten: one error type for the
/// binary, each variant keeping its cause (`#[source]`), printed with its chain.
#[derive(Debug, thiserror::Error)]
enum ArmdError {
    #[error(transparent)]
    Setup(#[from] SetupLoadError),
    #[error(transparent)]
    Rate(#[from] rate_bound::RateOutOfBounds),
    #[error("--wait-backend {} s is outside (0, {WAIT_BACKEND_MAX_S}] s", inchworm_kinematics::bounds::number(*.0))]
    WaitBackend(f64),
    #[error(transparent)]
    Cpu(#[from] rt_settings::CpuNotAllowed),
    #[error("--rt-priority must be 0..=99, got {0}")]
    RtPriority(i32),
    #[error("--telemetry-cap-mb {0} is beyond {max} MiB", max = u64::MAX >> 20)]
    TelemetryCap(u64),
    #[error(transparent)]
    StanceRecord(#[from] stance_record::RecordError),
    #[error("cannot install the signal handler: {0}")]
    SignalHandler(#[source] ctrlc::Error),
    #[error(transparent)]
    Daemon(#[from] inchworm_daemon::DaemonError),
    #[error("the run went on, but some records were not written:\n  {}", .0.join("\n  "))]
    RecordsUnwritten(Vec<String>),
}

fn main() {
    let args = Args::parse();
    args.verbose.apply();
    let code = match start(args) {
        Ok(()) => 0,
        Err(error) => {
            eprintln!("armd: error: {}", inchworm_cli_args::with_chain(&error));
            1
        }
    };
    std::process::exit(code);
}

fn start(args: Args) -> Result<(), ArmdError> {
    let (model, world) = args.setup.load()?;
    rate_bound::check_rate("--rate", args.rate)?;
    if !(args.wait_backend > 0.0 && args.wait_backend <= WAIT_BACKEND_MAX_S) {
        return Err(ArmdError::WaitBackend(args.wait_backend));
    }
    if let Some(cpu) = args.cpu {
        rt_settings::check_cpu(cpu)?;
    }
    if !(0..=99).contains(&args.rt_priority) {
        return Err(ArmdError::RtPriority(args.rt_priority));
    }
    let mut config = DaemonConfig::new(&args.instance.instance, model, world);
    config.rate_hz = args.rate;
    let parent = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&args.instance.instance));
    config.telemetry_bound = TelemetryBound::from_cap(telemetry_cap_bytes(args.telemetry_cap_mb)?);
    // The run folder is made by `daemon::run` once it owns the instance: a refused
    // start (a bad flag, a busy instance) leaves no empty folder.
    config.out_dir = OutDir::NewRunUnder(parent);
    config.remembered_stance = stance_record::read(&args.instance.instance, &config.world)?;
    config.record_stance = true;
    config.startup_timeout = Duration::from_secs_f64(args.wait_backend);
    config.rt = RtRequest {
        fifo_priority: (args.rt_priority > 0).then_some(args.rt_priority),
        lock_memory: !args.no_mlock,
        cpu: args.cpu,
        ..RtRequest::default()
    };
    let shutdown = Arc::new(AtomicBool::new(false));
    {
        let shutdown = shutdown.clone();
        ctrlc::set_handler(move || shutdown.store(true, Ordering::SeqCst))
            .map_err(ArmdError::SignalHandler)?;
    }
    eprintln!(
        "armd: instance {}, arm {} (span {:.3} m), world {} ({} bases), {} Hz; waiting for the backend",
        config.instance,
        config.model.name,
        config.model.span(),
        config.world.name,
        config.world.bases.len(),
        config.rate_hz
    );
    let report = run(config, shutdown)?;
    eprintln!(
        "armd: {} ticks, {} missed deadlines, {} telemetry rows ({} dropped, {} unwritten); output in {}",
        report.summary.counters.ticks,
        report.summary.counters.missed_deadlines,
        report.summary.telemetry_rows,
        report.summary.counters.telemetry_dropped,
        report.summary.telemetry_unwritten,
        report.out_dir.display()
    );
    if let Some(a) = report.summary.steady_state_allocations {
        eprintln!(
            "armd: loop thread in steady state ({} ticks): {} system allocations, {} system frees, {} pool blocks (iceoryx2's per-sample state)",
            a.ticks, a.counts.system_allocs, a.counts.system_frees, a.counts.pool_allocs
        );
    }
    eprintln!(
        "armd: the replay page of this run: armctl replay {}",
        report.out_dir.display()
    );
    if let Some(warning) = rate_bound::missed_rate_warning(
        report.summary.rate_hz,
        report.summary.counters.ticks,
        report.summary.counters.missed_deadlines,
    ) {
        eprintln!("armd: {warning}");
    }
    for (name, s) in &report.summary.latency_us {
        eprintln!(
            "armd: {name:<17} p50 {:>9.1} us  p99 {:>9.1} us  max {:>9.1} us  (n = {})",
            s.p50_us, s.p99_us, s.max_us, s.count
        );
    }
    if report.output_faults.is_empty() {
        return Ok(());
    }
    let faults: Vec<String> = report
        .output_faults
        .iter()
        .map(|e| inchworm_cli_args::with_chain(e))
        .collect();
    Err(ArmdError::RecordsUnwritten(faults))
}

/// `--telemetry-cap-mb` in bytes; 0 means no bound.
fn telemetry_cap_bytes(mib: u64) -> Result<Option<u64>, ArmdError> {
    if mib == 0 {
        return Ok(None);
    }
    mib.checked_mul(1 << 20)
        .map(Some)
        .ok_or(ArmdError::TelemetryCap(mib))
}
