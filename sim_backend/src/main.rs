//! `armsim`: a simulated arm as a process of its own: the boundary's runner
//! ([`inchworm_backend::run`]) serving a simulator chosen by name from
//! [`inchworm_sim::SIMULATORS`]. This file only reads the command line and
//! handles signals.
use clap::Parser;
use inchworm_backend::{run, InstanceArgs, RunConfig, SetupArgs, VerboseArgs, WaitMode};
use inchworm_sim::{SimulatorArg, SIMULATORS};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The Inchworm simulated arm: takes armd's setpoints over iceoryx2, applies
/// them to a simulated backend, and answers each with feedback (also every
/// 100 ms while no setpoint arrives). Stops cleanly on SIGINT or SIGTERM.
#[derive(Debug, Parser)]
#[command(name = "armsim", version)]
struct Args {
    #[command(flatten)]
    instance: InstanceArgs,
    #[command(flatten)]
    setup: SetupArgs,
    /// Which simulator answers the setpoints.
    #[command(flatten)]
    backend: SimulatorArg,
    /// Print the simulators and what each models, then exit.
    #[arg(long)]
    list_backends: bool,
    #[command(flatten)]
    verbose: VerboseArgs,
    /// How to wait for setpoints: sleep on the setpoint event (`event`), or
    /// busy-poll (`poll`, lowest latency, keeps one core at 100%).
    #[arg(long, value_enum, default_value_t = WaitMode::Event)]
    wait: WaitMode,
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbose.apply();
    if args.list_backends {
        for entry in SIMULATORS.entries() {
            println!("{:<10} {}", entry.name, entry.summary);
        }
        return ExitCode::SUCCESS;
    }
    let (arm, world) = match args.setup.load() {
        Ok(loaded) => loaded,
        Err(e) => {
            eprintln!("armsim: {e}");
            return ExitCode::from(2);
        }
    };
    let backend = match SIMULATORS.make(&args.backend.name) {
        Ok(backend) => backend,
        Err(e) => {
            eprintln!("armsim: --backend: {e}");
            return ExitCode::from(2);
        }
    };
    let config = RunConfig {
        instance: args.instance.instance,
        arm,
        world,
        wait: args.wait,
    };

    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
        eprintln!("armsim: cannot install the SIGINT/SIGTERM handler: {e}");
        return ExitCode::FAILURE;
    }
    eprintln!("{}", config.describe(&args.backend.name));
    match run(config, backend, &shutdown) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("armsim: {e}");
            ExitCode::FAILURE
        }
    }
}
