//! Where the daemon's newest sequence stands, kept in the state folder
//! (`<instance>.sequence.json`, beside the stance record) so that a daemon that
//! replaces one that ended mid-sequence (killed, crashed, told to exit) says the
//! sequence was interrupted at entry k and runs nothing of it. The command thread
//! writes it whenever the sequence changes entry or ends (never the loop); armd reads
//! it once, when its command thread starts.
use inchworm_protocol::{StateDir, StateDirError};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A sequence as a daemon last left it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SequenceRecord {
    pub id: u64,
    pub name: String,
    /// The entry it was on, from 1.
    pub entry: u16,
    pub entries: u16,
    pub entry_text: String,
    /// It was running or held at a checkpoint (a daemon that reads this was not
    /// there when it ended).
    pub under_way: bool,
}

/// Why the record cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum SequenceRecordError {
    #[error("the sequence record {path} cannot be read: {source}")]
    Unreadable { path: String, source: StateDirError },
    #[error("the sequence record {path} is not a sequence record: {reason}")]
    Malformed { path: String, reason: String },
}

fn name(instance: &str) -> String {
    format!("{instance}.sequence.json")
}

/// Where the record of `instance` is kept (for messages).
pub fn path(instance: &str) -> PathBuf {
    inchworm_protocol::default_location().join(name(instance))
}

/// The record an earlier daemon of `instance` left (`Ok(None)`: none).
pub fn read(instance: &str) -> Result<Option<SequenceRecord>, SequenceRecordError> {
    let shown = path(instance).display().to_string();
    let unreadable = |source| SequenceRecordError::Unreadable {
        path: shown.clone(),
        source,
    };
    let Some(text) = StateDir::open()
        .map_err(unreadable)?
        .read(&name(instance))
        .map_err(unreadable)?
    else {
        return Ok(None);
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| SequenceRecordError::Malformed {
            path: shown,
            reason: e.to_string(),
        })
}

/// Replaces the record of `instance` (written aside, then renamed).
pub fn write(instance: &str, record: &SequenceRecord) -> Result<(), StateDirError> {
    let text = serde_json::to_string(record).expect("a record serialises");
    StateDir::open()?.replace(&name(instance), text.as_bytes())
}
