//! armd: the Inchworm control daemon.
use clap::Parser;
use inchworm_daemon::rt_settings::RtRequest;
use inchworm_daemon::{run, DaemonConfig};
use inchworm_kinematics::{ArmModel, World};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Keeps the control loop off the system allocator (see `rt_allocator`).
#[global_allocator]
static ALLOCATOR: inchworm_daemon::rt_allocator::PoolingAllocator =
    inchworm_daemon::rt_allocator::PoolingAllocator;

/// The Inchworm control daemon: a fixed-rate loop that plans and runs steps of
/// the walking arm, publishing setpoints to a backend (armsim) over iceoryx2.
///
/// Start armsim with the same --instance, --arm and --world (armd refuses a backend that runs
/// another arm or world, and a second armd on the instance), then send goals with armctl.
/// armd takes the arm's state (latches, bases, joints) from the backend, so it can be
/// restarted with the arm anywhere. SIGINT or SIGTERM decelerates to a hold, writes
/// telemetry and histograms into --out, and exits 0.
#[derive(Debug, Parser)]
#[command(name = "armd", version)]
struct Args {
    /// Instance name: the prefix of every service, so instances never collide.
    #[arg(long, default_value = inchworm_protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// Arm model: a preset (default, seed) or a TOML file.
    #[arg(long, default_value = "default")]
    arm: String,
    /// World of bases: a preset (default) or a TOML file.
    #[arg(long, default_value = "default")]
    world: String,
    /// Control rate in Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Folder for telemetry.csv, histograms (*.hlog, *.hgrm) and summary.json [default: out/<instance>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// SCHED_FIFO priority for the loop thread (1-99); 0 keeps the default scheduler.
    #[arg(long, default_value_t = 80)]
    rt_priority: i32,
    /// Pin the loop thread to this CPU.
    #[arg(long)]
    cpu: Option<usize>,
    /// Do not lock memory (mlockall).
    #[arg(long)]
    no_mlock: bool,
    /// Seconds to wait for the backend's first feedback.
    #[arg(long, default_value_t = 10.0)]
    wait_backend: f64,
}

fn main() {
    let args = Args::parse();
    inchworm_protocol::set_log_level_quiet();
    let code = match start(args) {
        Ok(()) => 0,
        Err(message) => {
            eprintln!("armd: error: {message}");
            1
        }
    };
    std::process::exit(code);
}

fn start(args: Args) -> Result<(), String> {
    let model = ArmModel::load(&args.arm).map_err(|e| e.to_string())?;
    let world = World::load(&args.world).map_err(|e| e.to_string())?;
    if !(args.rate > 0.0 && args.rate <= 100_000.0) {
        return Err(format!(
            "--rate must be in (0, 100000] Hz, got {}",
            args.rate
        ));
    }
    if !(args.wait_backend.is_finite() && args.wait_backend > 0.0) {
        return Err(format!(
            "--wait-backend must be a positive number of seconds, got {}",
            args.wait_backend
        ));
    }
    if !(0..=99).contains(&args.rt_priority) {
        return Err(format!(
            "--rt-priority must be 0..=99, got {}",
            args.rt_priority
        ));
    }
    let mut config = DaemonConfig::new(&args.instance, model, world);
    config.rate_hz = args.rate;
    config.out_dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&args.instance));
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
            .map_err(|e| format!("cannot install the signal handler: {e}"))?;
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
    let report = run(config, shutdown).map_err(|e| e.to_string())?;
    eprintln!(
        "armd: {} ticks, {} missed deadlines, {} telemetry rows ({} dropped); output in {}",
        report.summary.counters.ticks,
        report.summary.counters.missed_deadlines,
        report.summary.telemetry_rows,
        report.summary.counters.telemetry_dropped,
        report.out_dir.display()
    );
    if let Some(a) = report.summary.steady_state_allocations {
        eprintln!(
            "armd: loop thread in steady state ({} ticks): {} system allocations, {} system frees, {} pool blocks (iceoryx2's per-sample state)",
            a.ticks, a.counts.system_allocs, a.counts.system_frees, a.counts.pool_allocs
        );
    }
    match &report.page {
        Ok((path, warnings)) => {
            eprintln!("armd: replay page {}", path.display());
            for w in warnings {
                eprintln!("armd: replay page warning: {w}");
            }
        }
        Err(e) => eprintln!("armd: no replay page: {e}"),
    }
    for (name, s) in &report.summary.latency_us {
        eprintln!(
            "armd: {name:<17} p50 {:>9.1} us  p99 {:>9.1} us  max {:>9.1} us  (n = {})",
            s.p50_us, s.p99_us, s.max_us, s.count
        );
    }
    Ok(())
}
