//! `armhw`: the hardware-driver stub as a backend process, in place of
//! `armsim`. Everything it does is in the `inchworm_hw` library and the
//! boundary's runner ([`inchworm_backend::run`]); this file only reads the
//! command line and handles signals.
use clap::Parser;
use inchworm_backend::{run, InstanceArgs, RunConfig, SetupArgs, VerboseArgs, WaitMode};
use inchworm_hw::{CycleTime, DriverOptions, HwBackend, Injection, FRAME_LOSS_LIMIT};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The Inchworm hardware-driver stub: seven CiA 402 servo drives (cyclic
/// synchronous position) and two electromagnet controllers on a simulated
/// cyclic fieldbus, driven as a real master drives them. Takes armd's
/// setpoints over iceoryx2 like armsim and answers each with feedback;
/// drive faults and lost frames are reported in the feedback and the
/// process keeps running. Stops cleanly on SIGINT or SIGTERM.
#[derive(Debug, Parser)]
#[command(name = "armhw", version)]
struct Args {
    #[command(flatten)]
    instance: InstanceArgs,
    #[command(flatten)]
    setup: SetupArgs,
    #[command(flatten)]
    verbose: VerboseArgs,
    /// Bus cycle in microseconds: 125 times a power of two, up to 8000.
    #[arg(long, value_name = "US", default_value = "1000")]
    cycle_us: CycleTime,
    /// Inject a fault (repeatable): `drive-fault:joint=J,at=SECONDS`,
    /// `frame-loss:rate=R`, `encoder-stuck:joint=J,at=SECONDS`,
    /// `latch-sensor-dead:end=E`, `drive-stuck:joint=J`. Joints 1 to 7,
    /// ends 0 and 1, times in seconds of bus time.
    #[arg(long, value_name = "SPEC")]
    inject: Vec<Injection>,
    /// How to wait for setpoints: sleep on the setpoint event (`event`), or
    /// busy-poll (`poll`, lowest latency, keeps one core at 100%).
    #[arg(long, value_enum, default_value_t = WaitMode::Event)]
    wait: WaitMode,
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbose.apply();
    let (arm, world) = match args.setup.load() {
        Ok(loaded) => loaded,
        Err(e) => {
            eprintln!("armhw: {e}");
            return ExitCode::from(2);
        }
    };
    let options = DriverOptions {
        cycle: args.cycle_us,
        ..DriverOptions::default()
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
        eprintln!("armhw: cannot install the SIGINT/SIGTERM handler: {e}");
        return ExitCode::FAILURE;
    }
    eprintln!(
        "armhw: instance `{}`, simulated bus, cycle {} us, frame-loss limit {} in a row, {} injected fault(s), arm `{}`, world `{}`",
        config.instance,
        options.cycle.micros(),
        FRAME_LOSS_LIMIT,
        args.inject.len(),
        config.arm.name,
        config.world.name,
    );
    match run(
        config,
        HwBackend::with_options(options, args.inject),
        &shutdown,
    ) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("armhw: {e}");
            ExitCode::FAILURE
        }
    }
}
