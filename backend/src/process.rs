//! A backend as a process of its own (armsim, armhw): the one way it runs
//! ([`run_until_signal`]): the runner started, stopped cleanly on SIGINT or SIGTERM,
//! every failure said on stderr under the program's name with the exit code it earns.
//! Its flags are `inchworm_cli_args::BackendProcessArgs`.
use crate::{run, Backend, RunConfig};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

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
