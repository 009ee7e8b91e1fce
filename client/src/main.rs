//! armctl: the Inchworm command line.
use clap::{Parser, Subcommand};

mod offline;

#[derive(Debug, Parser)]
#[command(name = "armctl", version, about = "Command line for the Inchworm walking arm")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    #[command(flatten)]
    Offline(offline::OfflineCommand),
}

fn main() {
    let cli = Cli::parse();
    let code = match cli.command {
        Command::Offline(cmd) => offline::run(cmd),
    };
    std::process::exit(code);
}
