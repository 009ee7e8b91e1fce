//! `armctl record-convert DIR`: `run.mcap` for a run folder recorded before
//! armd wrote one, from its `telemetry.csv` (and the older `telemetry.N.csv`
//! the rotation kept, oldest first), its histograms and `summary.json`. The
//! CSV has no goals: the goal channel stays empty. Log times start at the run
//! folder's name (its start time, UTC) when it is one, else at the CSV's
//! modification time less the run's length.
use crate::recording::{
    Clock, FinishedRecording, RecordingError, RecordingSetup, RunRecording, RECORDING_FILE,
};
use crate::telemetry_file::{read_ticks, TelemetryFileError, Tick};
use inchworm_kinematics::{ArmModel, World};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ConvertError {
    #[error("{0} has no telemetry.csv: nothing to convert")]
    NoTelemetry(PathBuf),
    #[error(transparent)]
    Telemetry(#[from] TelemetryFileError),
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

/// `telemetry.N.csv` (highest N first, the oldest records), then `telemetry.csv`.
fn telemetry_files(dir: &Path) -> Vec<PathBuf> {
    let mut rotated: Vec<(u32, PathBuf)> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .filter_map(|e| {
                    let name = e.file_name().into_string().ok()?;
                    let n = name.strip_prefix("telemetry.")?.strip_suffix(".csv")?;
                    Some((n.parse().ok()?, e.path()))
                })
                .collect()
        })
        .unwrap_or_default();
    rotated.sort_by_key(|r| std::cmp::Reverse(r.0));
    let mut files: Vec<PathBuf> = rotated.into_iter().map(|(_, p)| p).collect();
    let current = dir.join("telemetry.csv");
    if current.exists() {
        files.push(current);
    }
    files
}

/// The start time a run folder is named for (`20261213T162100.123Z`), in ns since the epoch.
pub fn folder_start_ns(dir: &Path) -> Option<u64> {
    let name = dir.file_name()?.to_str()?;
    let name = name.split('-').next()?; // `-2`: a second run in the same millisecond
    let (date, time) = name.split_once('T')?;
    if date.len() != 8 || time.len() < 7 {
        return None;
    }
    let rfc3339 = format!(
        "{}-{}-{}T{}:{}:{}",
        &date[0..4],
        &date[4..6],
        &date[6..8],
        &time[0..2],
        &time[2..4],
        &time[4..]
    );
    let t = humantime::parse_rfc3339(&rfc3339).ok()?;
    Some(t.duration_since(UNIX_EPOCH).ok()?.as_nanos() as u64)
}

/// Writes `dir/run.mcap` from the run folder's files, replacing one there.
pub fn convert_run_folder(
    dir: &Path,
    instance: &str,
    model: &ArmModel,
    world: &World,
    rate_hz: f64,
) -> Result<FinishedRecording, ConvertError> {
    let files = telemetry_files(dir);
    if files.is_empty() {
        return Err(ConvertError::NoTelemetry(dir.to_path_buf()));
    }
    let mut ticks: Vec<Tick> = Vec::new();
    for file in &files {
        ticks.extend(read_ticks(file)?);
    }
    let first = ticks.first().map_or(0, |t| t.wall_ns);
    let last = ticks.last().map_or(0, |t| t.wall_ns);
    let start = folder_start_ns(dir).unwrap_or_else(|| {
        let modified = std::fs::metadata(files.last().expect("a file"))
            .and_then(|m| m.modified())
            .unwrap_or_else(|_| SystemTime::now());
        let end = modified
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        end.saturating_sub(last - first)
    });
    let setup = RecordingSetup {
        instance,
        model,
        world,
        rate_hz,
    };
    let mut recording = RunRecording::create(
        &dir.join(RECORDING_FILE),
        &setup,
        Clock::starting_at(start, first),
        None,
    )?;
    for tick in &ticks {
        recording.record(tick);
    }
    Ok(recording.finish(dir)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_folder_name_is_its_start_time() {
        let ns = folder_start_ns(Path::new("out/x/20261213T162100.123Z")).unwrap();
        assert_eq!(ns, 1_797_178_860_123_000_000);
        let again = folder_start_ns(Path::new("20261213T162100.123Z-2")).unwrap();
        assert_eq!(again, ns);
        assert_eq!(folder_start_ns(Path::new("/tmp/some-run")), None);
    }

    #[test]
    fn rotated_files_come_first_oldest_first() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "telemetry.csv",
            "telemetry.1.csv",
            "telemetry.3.csv",
            "telemetry.2.csv",
        ] {
            std::fs::write(dir.path().join(name), "").unwrap();
        }
        let names: Vec<String> = telemetry_files(dir.path())
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "telemetry.3.csv",
                "telemetry.2.csv",
                "telemetry.1.csv",
                "telemetry.csv"
            ]
        );
    }
}
