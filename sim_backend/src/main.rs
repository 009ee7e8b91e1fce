//! `armsim`: a simulated arm as a process of its own: the boundary's runner
//! ([`inchworm_backend::run_until_signal`]) serving a simulator chosen by name
//! from [`inchworm_sim::SIMULATORS`]. This file only reads the command line.
use clap::Parser;
use inchworm_backend::{run_until_signal, RunConfig};
use inchworm_cli_args::BackendProcessArgs;
use inchworm_sim::{
    PhysicsArm, PhysicsBackend, PhysicsOptions, SimInjection, SimInjectionError, SimulatorArg,
    SIMULATORS,
};
use std::process::ExitCode;

/// The Inchworm simulated arm: takes armd's setpoints over iceoryx2, applies
/// them to a simulated backend, and answers each with feedback (also every
/// 100 ms while no setpoint arrives). Stops cleanly on SIGINT or SIGTERM.
#[derive(Debug, Parser)]
#[command(name = "armsim", version)]
struct Args {
    #[command(flatten)]
    process: BackendProcessArgs,
    /// Which simulator answers the setpoints.
    #[command(flatten)]
    backend: SimulatorArg,
    /// Print the simulators and what each models, then exit.
    #[arg(long)]
    list_backends: bool,
    /// A fault to start with (repeatable): `weak-magnet:end=E` (physics only), that
    /// end's magnet holding a twentieth of the rating.
    #[arg(long = "inject", value_name = "SPEC")]
    inject: Vec<SimInjection>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if args.list_backends {
        for entry in SIMULATORS.entries() {
            println!("{:<10} {}", entry.name, entry.summary);
        }
        return ExitCode::SUCCESS;
    }
    let (arm, world) = match args.process.load("armsim") {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let backend = if args.inject.is_empty() {
        match SIMULATORS.make(&args.backend.name) {
            Ok(backend) => backend,
            Err(e) => {
                eprintln!("armsim: --backend: {e}");
                return ExitCode::from(2);
            }
        }
    } else if args.backend.name == PhysicsArm::NAME {
        let mut options = PhysicsOptions::default();
        for injection in &args.inject {
            injection.apply(&mut options);
        }
        Box::new(PhysicsBackend::with_options(options))
    } else {
        let e = SimInjectionError::NotModelled {
            spec: format!("{:?}", args.inject),
            backend: args.backend.name.clone(),
        };
        eprintln!("armsim: {e}");
        return ExitCode::from(2);
    };
    let config = RunConfig {
        instance: args.process.instance.instance.clone(),
        arm,
        world,
        wait: args.process.wait,
    };
    let banner = config.describe(&args.backend.name);
    run_until_signal("armsim", config, backend, &banner)
}
