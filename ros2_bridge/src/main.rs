//! `armros2`: the daemon of an instance as a ROS 2 node over DDS, in pure Rust
//! (`ros2-client` on RustDDS; no ROS install is needed to build or run it).
//! It publishes `/joint_states`, `/tf`, `/tf_static`, `/robot_description`
//! and `/diagnostics`, and takes step and walk goals (`/inchworm/step`,
//! `/inchworm/walk`), stop and reset (`/inchworm/stop`, `/inchworm/reset`),
//! which it runs through the daemon's command service. It is off the daemon's
//! loop: a reader of the status topic and a client of the command service.
mod bridge;
mod diagnostics;
mod messages;

use clap::{Parser, ValueEnum};
use inchworm_cli_args::{InstanceArgs, SetupArgs, VerboseArgs};
use ros2_client::ServiceMapping;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// How services travel over DDS: the RMW of the ROS 2 side decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Mapping {
    /// rmw_fastrtps_cpp (the default RMW of Humble and Jazzy) and rmw_connextdds.
    Enhanced,
    /// rmw_cyclonedds_cpp.
    Cyclone,
}

#[derive(Debug, Parser)]
#[command(
    name = "armros2",
    about = "The Inchworm daemon as a ROS 2 node over DDS: joint states, tf, the URDF and diagnostics out; step, walk, stop and reset in"
)]
struct Cli {
    #[command(flatten)]
    instance: InstanceArgs,
    /// The daemon's arm and world (the frames and the URDF are built from them;
    /// a daemon with another setup is reported in /diagnostics and gets no /tf).
    #[command(flatten)]
    setup: SetupArgs,
    #[command(flatten)]
    verbose: VerboseArgs,
    /// The DDS domain, as ROS 2's ROS_DOMAIN_ID (0 to 232).
    #[arg(long, env = "ROS_DOMAIN_ID", default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: u16,
    /// Use only the loopback interface: DDS discovery and data stay on this host
    /// (ROS 2 nodes on the host need the same; see docs/ROS2.md).
    #[arg(long)]
    loopback_only: bool,
    /// The service mapping of the ROS 2 side's RMW, for /inchworm/stop and /inchworm/reset.
    #[arg(long, value_enum, default_value_t = Mapping::Enhanced)]
    service_mapping: Mapping,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cli.verbose.apply();
    let (model, world) = match cli.setup.load() {
        Ok(setup) => setup,
        Err(e) => {
            eprintln!("armros2: {e}");
            return ExitCode::from(2);
        }
    };
    let options = bridge::Options {
        instance: cli.instance.instance.clone(),
        domain_id: cli.domain_id,
        loopback_only: cli.loopback_only,
        service_mapping: match cli.service_mapping {
            Mapping::Enhanced => ServiceMapping::Enhanced,
            Mapping::Cyclone => ServiceMapping::Cyclone,
        },
        model,
        world,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let on_signal = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || on_signal.store(true, Ordering::Relaxed)) {
        eprintln!("armros2: cannot install the signal handler: {e}");
        return ExitCode::from(1);
    }
    eprintln!(
        "armros2: instance `{}` on ROS 2 domain {}{}",
        options.instance,
        options.domain_id,
        if options.loopback_only {
            " (loopback only)"
        } else {
            ""
        }
    );
    match bridge::run(&options, &stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("armros2: {e}");
            ExitCode::from(1)
        }
    }
}
