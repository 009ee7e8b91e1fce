//! Why a page could not be written.
use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum PageError {
    #[error("cannot read {path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{path}: no column `{column}` in the header")]
    MissingColumn { path: PathBuf, column: String },
    #[error("{path} line {line}: `{value}` in column `{column}` is not a number")]
    BadNumber {
        path: PathBuf,
        line: usize,
        column: String,
        value: String,
    },
    #[error("{path} line {line}: `{value}` in column `{column}` is not a known code ({reason})")]
    BadCode {
        path: PathBuf,
        line: usize,
        column: String,
        value: String,
        reason: String,
    },
    #[error("{path}: no telemetry rows (the run recorded no tick)")]
    Empty { path: PathBuf },
    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },
}
