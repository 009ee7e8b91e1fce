//! Event ids on the daemon's event service.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum DaemonEvent {
    GoalFinished = 1,
    Latched = 2,
    Unlatched = 3,
    Fault = 4,
    /// The daemon published a new status sample.
    StatusUpdated = 5,
}

impl DaemonEvent {
    pub fn id(self) -> usize {
        self as usize
    }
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
