//! Event ids on the daemon's event service.

/// What the daemon signals on its events service; the discriminant is the iceoryx2 event id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum DaemonEvent {
    /// A goal ended (succeeded, rejected or aborted); the outcome is in the status.
    GoalFinished = 1,
    /// An end's latch was confirmed by the backend.
    Latched = 2,
    /// An end's release was confirmed by the backend.
    Unlatched = 3,
    /// The daemon detected a fault (the reason is in the status).
    Fault = 4,
    /// The daemon published a new status sample.
    StatusUpdated = 5,
}

impl DaemonEvent {
    /// The iceoryx2 event id of this event.
    pub fn id(self) -> usize {
        self as usize
    }
    /// The event with iceoryx2 event id `id`, or `None` for an id this version does not know.
    pub fn from_id(id: usize) -> Option<DaemonEvent> {
        match id {
            1 => Some(DaemonEvent::GoalFinished),
            2 => Some(DaemonEvent::Latched),
            3 => Some(DaemonEvent::Unlatched),
            4 => Some(DaemonEvent::Fault),
            5 => Some(DaemonEvent::StatusUpdated),
            _ => None,
        }
    }
}
