//! The flags a backend process (armsim, armhw) takes beyond [`crate::SetupArgs`]:
//! [`BackendProcessArgs`]. The boundary's `run_until_signal` runs the process they configure.
use crate::{InstanceArgs, SetupArgs, VerboseArgs};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::WaitMode;
use std::process::ExitCode;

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
    #[arg(long, default_value = WaitMode::Event.name(), value_parser = wait_mode())]
    pub wait: WaitMode,
}

/// `--wait`'s values, by [`WaitMode::name`] (clap lists them in `--help`).
fn wait_mode() -> impl TypedValueParser<Value = WaitMode> {
    PossibleValuesParser::new(WaitMode::ALL.map(WaitMode::name))
        .try_map(|name: String| WaitMode::from_name(&name).ok_or("not a wait mode"))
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        process: BackendProcessArgs,
    }

    #[test]
    fn wait_defaults_to_the_event_and_takes_poll() {
        assert_eq!(Cli::parse_from(["x"]).process.wait, WaitMode::Event);
        let cli = Cli::parse_from(["x", "--wait", "poll"]);
        assert_eq!(cli.process.wait, WaitMode::Poll);
    }

    #[test]
    fn an_unknown_wait_mode_is_refused_naming_the_known_ones() {
        let e = Cli::try_parse_from(["x", "--wait", "spin"]).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("event") && text.contains("poll"), "{text}");
    }
}
