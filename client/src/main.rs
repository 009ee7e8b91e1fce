//! armctl: the Inchworm command line.
use clap::{Parser, Subcommand};

/// Keeps the hosted control loop off the system allocator (see armd's `rt_allocator`).
#[global_allocator]
static ALLOCATOR: inchworm_daemon::rt::rt_allocator::PoolingAllocator =
    inchworm_daemon::rt::rt_allocator::PoolingAllocator;

mod bench;
mod daemon_link;
mod demo;
mod goal_commands;
mod ground_link;
mod hosted_station;
mod jog_commands;
mod jog_interactive;
mod metrics;
mod offline;
mod plan_commands;
mod record_convert;
mod replay;
mod sequence_commands;
mod sequence_file;
mod status_view;
mod tracking_report;
mod view;

/// Command line for the Inchworm walking arm: offline kinematics (fk, ik,
/// model, bases), goals for a running daemon (status, step, walk, stop), and
/// a one-command demo that hosts the daemon and the simulator itself.
#[derive(Debug, Parser)]
#[command(name = "armctl", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Instance name: the prefix of the daemon's services [default: inchworm;
    /// demo-<pid> for demo, bench-<pid> for bench]. Before or after the subcommand.
    #[arg(long, global = true, value_name = "NAME")]
    instance: Option<String>,
    /// Show iceoryx2's own warnings and infos (hidden by default; `IOX2_LOG_LEVEL` also works).
    #[arg(long, global = true)]
    verbose: bool,
    /// Reach the daemon on another host through its armgw: a zenoh locator,
    /// tls/HOST:PORT (tcp/HOST:PORT with --plaintext). For status, step, walk,
    /// stop, estop, reset, proceed, `jog joint`, `jog cartesian` and view. Before or
    /// after the subcommand.
    #[arg(long, global = true, value_name = "LOCATOR")]
    connect: Option<String>,
    /// With --connect: the folder with this console's ca.pem, cert.pem and key.pem
    /// (deploy/make-test-certs.sh makes one per role).
    #[arg(long, global = true, value_name = "DIR", env = "INCHWORM_TLS_DIR")]
    tls_dir: Option<std::path::PathBuf>,
    /// With --connect: a plain TCP link, neither encrypted nor authenticated.
    #[arg(long, global = true)]
    plaintext: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    #[command(flatten)]
    Offline(offline::OfflineCommand),
    /// Show the daemon's status.
    Status(goal_commands::Connection),
    /// Step the free end onto BASE; waits for the outcome unless --no-wait.
    Step {
        base: String,
        #[command(flatten)]
        goal: goal_commands::GoalArgs,
    },
    /// Step onto each BASE in turn, or with --to along the route to BASE
    /// (the fewest steps, as `armctl route` finds it; refused before any
    /// motion when there is none); waits for the outcome unless --no-wait.
    Walk {
        #[arg(required_unless_present = "to", conflicts_with = "to")]
        bases: Vec<String>,
        /// Walk the route to this base instead of a list of bases (give
        /// --arm and --world as armd was started with).
        #[arg(long, value_name = "BASE")]
        to: Option<String>,
        #[command(flatten)]
        setup: plan_commands::Setup,
        #[command(flatten)]
        goal: goal_commands::GoalArgs,
    },
    /// Dry-run one step onto BASE from where the arm stands, with the daemon's
    /// own planner: its phases, their durations and the nearest obstacle of
    /// each, or why it cannot be done (exit 1). Nothing moves. Give --arm and
    /// --world as armd was started with: a daemon that plans with another arm
    /// or world is refused (its status carries their fingerprints).
    Plan {
        base: String,
        #[command(flatten)]
        args: plan_commands::SetupArgs,
    },
    /// The shortest route from where the arm stands to BASE: the fewest steps
    /// (not the least time), found by a breadth-first search over the bases,
    /// each step planned by the daemon's own planner from where the step before
    /// ends. Ties go to the bases in world order. Prints each step, or why there
    /// is no route (exit 1). Nothing moves; `armctl walk --to BASE` walks it.
    Route {
        base: String,
        #[command(flatten)]
        args: plan_commands::SetupArgs,
    },
    /// Decelerate to a hold and end the running goal (aborted: stopped by request).
    Stop(goal_commands::Connection),
    /// Emergency stop: every joint decelerates at its acceleration limit, then the
    /// brakes engage, in any phase; goals are refused until `--release` and `reset`.
    Estop(goal_commands::EstopArgs),
    /// Jog one joint or the free end while commands keep coming (a 200 ms deadman);
    /// without a subcommand, from the terminal's keys; `jog latency` measures
    /// key-to-motion.
    Jog(jog_commands::JogArgs),
    /// Acknowledge a latch-mismatch or tracking-error fault once the arm has been checked
    /// (refused while the fault's cause is still there), or ask the backend to clear its
    /// own fault (a driver's drive fault: fault reset and enable where the arm is).
    /// Exits 1 unless the fault is cleared.
    Reset(goal_commands::Connection),
    /// A sequence file of steps, walks, waits and checkpoints: `check` dry-runs it
    /// with the daemon's planner (nothing moves), `run` hands it to the daemon.
    Sequence(sequence_commands::SequenceArgs),
    /// Go on from the checkpoint the daemon's sequence holds at.
    Proceed(goal_commands::Connection),
    /// Walk two steps (first base to second to third) with armd and armsim in this process.
    Demo(demo::DemoArgs),
    /// Latency benchmarks beside baselines measured in the same run.
    Bench(bench::BenchArgs),
    /// Write (or rewrite) walk.html, the replay page, in a run's folder; give --arm and --world
    /// the ones the run used.
    Replay(replay::ReplayArgs),
    /// Write (or rewrite) run.mcap, the MCAP recording, in a run's folder from its
    /// telemetry.csv (for runs from before armd wrote one); give --arm and --world the
    /// ones the run used.
    RecordConvert(record_convert::RecordConvertArgs),
    /// Serve the live 3D view of a running daemon in the browser; give --arm and --world the
    /// daemon's.
    View(view::ViewArgs),
    /// Serve a running daemon's figures for Prometheus (`GET /metrics`, Prometheus text format) on
    /// 127.0.0.1: loop ticks, missed deadlines, goals by outcome, faults, backend health.
    Metrics(metrics::MetricsArgs),
}

fn main() {
    let cli = Cli::parse();
    if cli.verbose {
        inchworm_protocol::set_log_level_exactly(inchworm_protocol::LogLevel::Info);
    } else {
        inchworm_protocol::set_log_level_quiet();
    }
    if !matches!(
        cli.command,
        Command::Demo(_) | Command::Bench(_) | Command::View(_) | Command::Metrics(_)
    ) {
        exit_quietly_on_a_closed_pipe();
    }
    let remote = cli.connect.as_deref().map(|locator| {
        ground_link::RemoteTarget::from_flags(locator, cli.tls_dir.as_deref(), cli.plaintext)
            .unwrap_or_else(|e| {
                eprintln!("armctl: {}", inchworm_cli_args::with_chain(&e));
                std::process::exit(2);
            })
    });
    let over_link = matches!(
        cli.command,
        Command::Status(_)
            | Command::Step { .. }
            | Command::Stop(_)
            | Command::Estop(_)
            | Command::Reset(_)
            | Command::Proceed(_)
            | Command::View(_)
    ) || matches!(&cli.command, Command::Walk { to: None, .. })
        || matches!(&cli.command, Command::Jog(j) if matches!(j.what, Some(jog_commands::JogWhat::Joint { .. } | jog_commands::JogWhat::Cartesian { .. })));
    if remote.is_some() && !over_link {
        eprintln!("armctl: --connect serves status, step, walk (a list of bases), stop, estop, reset, proceed, timed jogs (`jog joint`, `jog cartesian`) and view (the HTML page); run the others on the arm's host");
        std::process::exit(2);
    }
    let instance = cli.instance;
    let daemon = || {
        instance
            .clone()
            .unwrap_or_else(|| inchworm_protocol::DEFAULT_INSTANCE.to_string())
    };
    let code = match cli.command {
        Command::Offline(cmd) => offline::run(cmd),
        Command::Status(mut c) => {
            c.instance = daemon();
            c.remote = remote;
            report(goal_commands::status(&c))
        }
        Command::Step { base, mut goal } => {
            goal.connection.instance = daemon();
            goal.connection.remote = remote;
            report(goal_commands::step(&goal, &base))
        }
        Command::Walk {
            bases,
            to,
            setup,
            mut goal,
        } => {
            goal.connection.instance = daemon();
            goal.connection.remote = remote;
            match to {
                Some(base) => report(plan_commands::walk_to(&goal, &setup, &base)),
                None => report(goal_commands::walk(&goal, &bases, 0.0)),
            }
        }
        Command::Plan { base, mut args } => {
            args.instance = daemon();
            report(plan_commands::plan(&args, &base))
        }
        Command::Route { base, mut args } => {
            args.instance = daemon();
            report(plan_commands::route(&args, &base))
        }
        Command::Stop(mut c) => {
            c.instance = daemon();
            c.remote = remote;
            report(goal_commands::stop(&c))
        }
        Command::Demo(mut args) => {
            args.instance = instance;
            report(demo::run(&args))
        }
        Command::Bench(mut args) => {
            args.instance = instance;
            report(bench::run(&args))
        }
        Command::Jog(mut args) => {
            args.instance = daemon();
            args.remote = remote;
            report(jog_commands::run(&args))
        }
        Command::Estop(mut args) => {
            args.connection.instance = daemon();
            args.connection.remote = remote;
            report(goal_commands::estop(&args))
        }
        Command::Reset(mut c) => {
            c.instance = daemon();
            c.remote = remote;
            report(goal_commands::reset(&c))
        }
        Command::Sequence(mut args) => {
            args.instance = daemon();
            report(sequence_commands::run(&args))
        }
        Command::Proceed(mut c) => {
            c.instance = daemon();
            c.remote = remote;
            report(sequence_commands::proceed(&c))
        }
        Command::Replay(args) => report(replay::run(&args)),
        Command::RecordConvert(args) => report(record_convert::run(&args, &daemon())),
        Command::View(mut args) => {
            args.instance = daemon();
            args.remote = remote;
            report(view::run(&args))
        }
        Command::Metrics(mut args) => {
            args.instance = daemon();
            report(metrics::run(&args))
        }
    };
    std::process::exit(code);
}

/// `armctl status | head -1`: when the reader closes the pipe, end as a shell
/// tool does (killed by SIGPIPE, no message) instead of panicking in `println!`.
/// Not for the commands that host sockets or serve pages (demo, bench, view),
/// which must outlive a peer that goes away.
fn exit_quietly_on_a_closed_pipe() {
    // SAFETY: restores the default disposition of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Why an armctl command failed: one error for the binary, a variant per command's own.
#[derive(Debug, thiserror::Error)]
enum ArmctlError {
    #[error(transparent)]
    Link(#[from] daemon_link::LinkError),
    #[error(transparent)]
    Plan(#[from] plan_commands::PlanCommandError),
    #[error(transparent)]
    Jog(#[from] jog_commands::JogError),
    #[error(transparent)]
    Sequence(#[from] sequence_commands::SequenceCommandError),
    #[error(transparent)]
    Demo(#[from] demo::DemoError),
    #[error(transparent)]
    Bench(#[from] bench::BenchError),
    #[error(transparent)]
    Replay(#[from] replay::ReplayError),
    #[error(transparent)]
    RecordConvert(#[from] record_convert::RecordConvertError),
    #[error(transparent)]
    View(#[from] view::ViewError),
    #[error(transparent)]
    Metrics(#[from] metrics::MetricsError),
}

/// The command's exit code; a failure is printed with its causes and exits 1.
fn report<E: Into<ArmctlError>>(result: Result<i32, E>) -> i32 {
    match result.map_err(Into::into) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("armctl: {}", inchworm_cli_args::with_chain(&e));
            1
        }
    }
}
