//! One folder per armd run: `<parent>/<start time>/` (UTC, ISO 8601 basic
//! format, for example `20261213T162100.123Z`), never an earlier run's, and a
//! `latest` symbolic link in `<parent>` that points at the newest one.
use std::path::{Path, PathBuf};
use std::time::SystemTime;
use thiserror::Error;

/// The name of the link to the newest run in the parent folder.
pub const LATEST: &str = "latest";

#[derive(Debug, Error)]
pub enum RunFolderError {
    #[error("cannot create the run folder {path}: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot point {link} at {target}: {source}")]
    Link {
        link: PathBuf,
        target: PathBuf,
        source: std::io::Error,
    },
}

/// Creates a new folder for a run that starts at `start` under `parent`
/// (created if missing) and points `<parent>/latest` at it. A folder of that
/// name that exists already (two starts in one millisecond) is never reused:
/// `-2`, `-3`, ... is appended.
pub fn create(parent: &Path, start: SystemTime) -> Result<PathBuf, RunFolderError> {
    std::fs::create_dir_all(parent).map_err(|source| RunFolderError::Create {
        path: parent.to_path_buf(),
        source,
    })?;
    let stem = folder_name(start);
    let mut n = 1u32;
    let folder = loop {
        let name = if n == 1 {
            stem.clone()
        } else {
            format!("{stem}-{n}")
        };
        let path = parent.join(name);
        match std::fs::create_dir(&path) {
            Ok(()) => break path,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => n += 1,
            Err(source) => return Err(RunFolderError::Create { path, source }),
        }
    };
    point_latest_at(parent, &folder)?;
    Ok(folder)
}

/// `20261213T162100.123Z` for 2026-12-13 16:21:00.123 UTC.
pub fn folder_name(start: SystemTime) -> String {
    humantime::format_rfc3339_millis(start)
        .to_string()
        .chars()
        .filter(|c| *c != '-' && *c != ':')
        .collect()
}

/// Replaces `<parent>/latest` with a relative link to `folder`, atomically
/// (a new link under a temporary name, renamed over the old one).
fn point_latest_at(parent: &Path, folder: &Path) -> Result<(), RunFolderError> {
    let link = parent.join(LATEST);
    let target = PathBuf::from(folder.file_name().expect("a run folder has a name"));
    let temporary = parent.join(format!(".{LATEST}.{}", std::process::id()));
    let link_error = |source| RunFolderError::Link {
        link: link.clone(),
        target: target.clone(),
        source,
    };
    let _ = std::fs::remove_file(&temporary);
    std::os::unix::fs::symlink(&target, &temporary).map_err(link_error)?;
    std::fs::rename(&temporary, &link).map_err(link_error)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn the_folder_is_named_for_the_start_time_in_utc() {
        let t = UNIX_EPOCH + Duration::from_millis(1_797_178_860_123);
        assert_eq!(folder_name(t), "20261213T162100.123Z");
    }

    #[test]
    fn a_second_run_gets_a_new_folder_and_latest_follows_it() {
        let dir = tempfile::tempdir().unwrap();
        let t = SystemTime::now();
        let first = create(dir.path(), t).unwrap();
        std::fs::write(first.join("telemetry.csv"), "first run").unwrap();
        // The same start time: the earlier folder must not be reused.
        let second = create(dir.path(), t).unwrap();
        assert_ne!(first, second);
        assert_eq!(
            std::fs::read_to_string(first.join("telemetry.csv")).unwrap(),
            "first run"
        );
        let latest = std::fs::canonicalize(dir.path().join(LATEST)).unwrap();
        assert_eq!(latest, std::fs::canonicalize(&second).unwrap());
    }
}
