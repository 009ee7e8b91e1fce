//! A backend as a process of its own (armsim, armhw): the flags a backend
//! process takes beyond [`crate::SetupArgs`] ([`BackendProcessArgs`]), and the one way
//! it runs ([`run_until_signal`]): the arm and world loaded, the runner
//! started, stopped cleanly on SIGINT or SIGTERM, every failure said on
//! stderr under the program's name with the exit code it earns.
use crate::{run, Backend, InstanceArgs, RunConfig, SetupArgs, VerboseArgs, WaitMode};
use inchworm_kinematics::{ArmModel, World};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// `--instance`, `--arm`, `--world`, `--verbose` and `--wait`: what every
/// backend process takes.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct BackendProcessArgs {
    #[command(flatten)]
    pub instance: InstanceArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
    #[command(flatten)]
    pub verbose: VerboseArgs,
    /// How to wait for setpoints: sleep on the setpoint event (`event`), or
    /// busy-poll (`poll`, lowest latency, keeps one core at 100%).
    #[arg(long, value_enum, default_value_t = WaitMode::Event)]
    pub wait: WaitMode,
}

impl BackendProcessArgs {
    /// Applies `--verbose`, then loads the arm and world; a bad one is said
    /// under `program` and earns exit code 2 (a usage error).
    pub fn load(&self, program: &str) -> Result<(ArmModel, World), ExitCode> {
        self.verbose.apply();
        self.setup.load().map_err(|e| {
            eprintln!("{program}: {e}");
            ExitCode::from(2)
        })
    }

    /// The runner's configuration for the loaded arm and world.
    pub fn config(&self, arm: ArmModel, world: World) -> RunConfig {
        RunConfig {
            instance: self.instance.instance.clone(),
            arm,
            world,
            wait: self.wait,
        }
    }
}

/// Runs `backend` under `config` until SIGINT or SIGTERM, after printing
/// `banner` (what runs, for the person who started it). Exit code 0 on a
/// clean stop, 1 when the handler cannot be installed or the runner fails.
pub fn run_until_signal<B: Backend>(
    program: &str,
    config: RunConfig,
    backend: B,
    banner: &str,
) -> ExitCode {
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
        eprintln!("{program}: cannot install the SIGINT/SIGTERM handler: {e}");
        return ExitCode::FAILURE;
    }
    eprintln!("{banner}");
    match run(config, backend, &shutdown) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{program}: {e}");
            ExitCode::FAILURE
        }
    }
}
