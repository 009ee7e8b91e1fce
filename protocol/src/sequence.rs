//! Sequences on the wire (issue 16): the entries `armctl sequence run` hands the
//! daemon inside a [`crate::Command`], and where the daemon's run of one stands, in
//! [`crate::Status`]. The file's own form (TOML) and its typed entries are the
//! client's and the planner's; this is only what crosses.
use crate::payload::{Name, Reason};
use crate::wire_enum::UnknownCode;
use iceoryx2::prelude::*;

/// Most entries in one sequence file.
pub const MAX_SEQUENCE_ENTRIES: usize = 32;
/// Most wire items in one sequence (a walk takes one item per base).
pub const MAX_SEQUENCE_ITEMS: usize = 64;
/// Longest wait of one entry (s): a day.
pub const MAX_SEQUENCE_WAIT_S: f64 = 86_400.0;

crate::wire_enum! {
    /// What one wire item of a sequence is.
    pub enum SequenceItemKind ("sequence item kind") {
        /// A step onto `base`.
        Step = 1 => "step",
        /// One base of a walk; the consecutive items of one entry are its bases in order.
        Walk = 2 => "walk",
        /// A wait of `wait_ms` in double support.
        Wait = 3 => "wait",
        /// A hold until `armctl proceed`; `base` carries the checkpoint's label.
        Checkpoint = 4 => "checkpoint",
    }
}

/// One item: an entry, or one base of a walk entry.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct SequenceItem {
    /// The entry's number in the file, from 1.
    pub entry: u16,
    /// A [`SequenceItemKind`] as u8.
    pub kind: u8,
    pub _pad: u8,
    /// The wait (kind `Wait`), ms.
    pub wait_ms: u32,
    /// The base (step, walk) or the label (checkpoint).
    pub base: Name,
}

impl SequenceItem {
    pub const fn none() -> SequenceItem {
        SequenceItem {
            entry: 0,
            kind: 0,
            _pad: 0,
            wait_ms: 0,
            base: Name::empty(),
        }
    }
}

/// A whole sequence as `armctl sequence run` sends it (kind `SequenceRun`).
// serde derives arrays of at most 32; serde_with carries the 64 items.
#[serde_with::serde_as]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct SequenceRequest {
    /// The sequence's name (the file's), for status and the log.
    pub name: Name,
    /// Entries in the file (an entry with nothing to do sends no item: a `walk --to`
    /// whose base an end already holds).
    pub entries: u16,
    /// Items used in `items`.
    pub count: u16,
    pub _pad: [u8; 4],
    #[serde_as(as = "[_; MAX_SEQUENCE_ITEMS]")]
    pub items: [SequenceItem; MAX_SEQUENCE_ITEMS],
}

impl SequenceRequest {
    pub const fn none() -> SequenceRequest {
        SequenceRequest {
            name: Name::empty(),
            entries: 0,
            count: 0,
            _pad: [0; 4],
            items: [SequenceItem::none(); MAX_SEQUENCE_ITEMS],
        }
    }
    /// The items in use.
    pub fn items(&self) -> &[SequenceItem] {
        &self.items[..usize::from(self.count).min(MAX_SEQUENCE_ITEMS)]
    }
}

crate::wire_enum! {
    /// Where the daemon's newest sequence stands, in [`SequenceStatus`].
    pub enum SequenceState ("sequence state") {
        /// No sequence since the daemon started.
        None = 0 => "none",
        /// An entry runs (a goal, or a wait).
        Running = 1 => "running",
        /// Held at a checkpoint until `armctl proceed`.
        AtCheckpoint = 2 => "at-checkpoint",
        /// Every entry done.
        Succeeded = 3 => "succeeded",
        /// Ended before its last entry (`cause`, `reason` and `entry` say where and why).
        Aborted = 4 => "aborted",
        /// A daemon before this one was running it when it ended; it is not resumed.
        Interrupted = 5 => "interrupted",
    }
}

/// The daemon's newest sequence, in [`crate::Status`].
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct SequenceStatus {
    /// The sequence's id (numbered with the goals; 0: none).
    pub id: u64,
    /// A [`SequenceState`] as u8.
    pub state: u8,
    /// Why it ended without succeeding, an [`crate::AbortCause`] as u8 (0: it did not).
    pub cause: u8,
    /// The entry it is on, or ended on, from 1 (0: none).
    pub entry: u16,
    /// Entries in the sequence.
    pub entries: u16,
    /// The next checkpoint at or after `entry` (0: none left).
    pub next_checkpoint: u16,
    pub name: Name,
    /// The entry it is on, for people (`step wall`, `checkpoint "look"`).
    pub entry_text: Reason,
    /// How it ended, for people (empty while it runs).
    pub reason: Reason,
}

impl SequenceStatus {
    pub const fn none() -> SequenceStatus {
        SequenceStatus {
            id: 0,
            state: SequenceState::None as u8,
            cause: 0,
            entry: 0,
            entries: 0,
            next_checkpoint: 0,
            name: Name::empty(),
            entry_text: Reason::empty(),
            reason: Reason::empty(),
        }
    }
    pub fn state(&self) -> Result<SequenceState, UnknownCode> {
        SequenceState::try_from(self.state)
    }
    /// The sequence is under way (running or held at a checkpoint).
    pub fn is_active(&self) -> bool {
        matches!(
            self.state(),
            Ok(SequenceState::Running | SequenceState::AtCheckpoint)
        )
    }
}
