//! Offline commands that need no daemon: fk, ik, model, bases.
use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum OfflineCommand {
    /// Placeholder until the kinematics commands land.
    Model,
}

/// Runs the command; returns the process exit code.
pub fn run(cmd: OfflineCommand) -> i32 {
    match cmd {
        OfflineCommand::Model => 1,
    }
}
