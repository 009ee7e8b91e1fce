//! Why a page could not be written.
use inchworm_recording::TelemetryFileError;
use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum PageError {
    #[error("cannot read {path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error(transparent)]
    Telemetry(#[from] TelemetryFileError),
    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },
}
