//! `armhw`: the hardware-driver stub as a backend process, in place of
//! `armsim`. Everything it does is in the `inchworm_hw` library and the
//! boundary's runner ([`inchworm_backend::run_until_signal`]); this file
//! only reads the command line.
use clap::Parser;
use inchworm_backend::{run_until_signal, RunConfig};
use inchworm_cli_args::BackendProcessArgs;
use inchworm_hw::{CycleTime, DriverOptions, HwBackend, Injection, FRAME_LOSS_LIMIT};
use std::process::ExitCode;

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
    process: BackendProcessArgs,
    /// Bus cycle in microseconds: 125 times a power of two, up to 8000.
    #[arg(long, value_name = "US", default_value = "1000")]
    cycle_us: CycleTime,
    /// Inject a fault (repeatable): `drive-fault:joint=J,at=SECONDS`,
    /// `frame-loss:rate=R`, `encoder-stuck:joint=J,at=SECONDS`,
    /// `latch-sensor-dead:end=E`, `drive-stuck:joint=J`. Joints 1 to 7,
    /// ends 0 and 1, times in seconds of bus time.
    #[arg(long, value_name = "SPEC")]
    inject: Vec<Injection>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let (arm, world) = match args.process.load("armhw") {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let options = DriverOptions {
        cycle: args.cycle_us,
        ..DriverOptions::default()
    };
    let config = RunConfig {
        instance: args.process.instance.instance.clone(),
        arm,
        world,
        wait: args.process.wait,
    };
    let banner = format!(
        "armhw: instance `{}`, simulated bus, cycle {} us, frame-loss limit {} in a row, {} injected fault(s), arm `{}`, world `{}`",
        config.instance,
        options.cycle.micros(),
        FRAME_LOSS_LIMIT,
        args.inject.len(),
        config.arm.name,
        config.world.name,
    );
    let backend = HwBackend::with_options(options, args.inject);
    run_until_signal("armhw", config, backend, &banner)
}
