//! `armctl record-convert DIR`: writes `run.mcap` into a run folder recorded
//! before armd wrote one, from its `telemetry.csv` (`inchworm-recording`'s
//! `convert`), so that older runs open in Foxglove, Lichtblick, PlotJuggler
//! and Rerun too.
use clap::Args;
use inchworm_recording::convert_run_folder;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RecordConvertArgs {
    /// A run's folder: telemetry.csv (and telemetry.N.csv), *.hgrm, summary.json.
    dir: PathBuf,
    /// `--arm` and `--world`: the ones the run used.
    #[command(flatten)]
    setup: inchworm_cli_args::SetupArgs,
    /// The loop rate the run had (Hz), noted in the file's metadata.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
}

/// Why `armctl record-convert` wrote no recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordConvertError {
    #[error(transparent)]
    Setup(#[from] inchworm_cli_args::SetupLoadError),
    #[error(transparent)]
    Convert(#[from] inchworm_recording::ConvertError),
}

pub fn run(args: &RecordConvertArgs, instance: &str) -> Result<i32, RecordConvertError> {
    let (model, world) = args.setup.load()?;
    let done = convert_run_folder(&args.dir, instance, &model, &world, args.rate)?;
    let shown = std::fs::canonicalize(&done.path).unwrap_or(done.path);
    println!("recording: {} ({} ticks)", shown.display(), done.recorded);
    Ok(0)
}
