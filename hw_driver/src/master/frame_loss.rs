//! Counting lost bus frames. A cycle whose working counter is not the
//! expected one is lost: its inputs are stale. Isolated losses are
//! tolerated and counted; [`FRAME_LOSS_LIMIT`] losses in a row are a fault.
//!
//! libfranka stops after 20 missed 1 kHz cycles. We stop after 10: the arm
//! hangs by one magnet, and at the joint speed limit (1 rad/s) ten blind
//! cycles at 1 kHz are already 10 mrad of unobserved motion.

/// Consecutive lost frames that make a bus fault.
pub const FRAME_LOSS_LIMIT: u32 = 10;

/// What one cycle's frame means for the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameVerdict {
    /// The frame came back whole.
    Received,
    /// Lost, but fewer than the limit in a row: tolerated.
    Tolerated {
        /// Lost in a row, this one included.
        consecutive: u32,
    },
    /// The limit was reached with this frame.
    Fault {
        /// Lost in a row, this one included.
        consecutive: u32,
    },
}

/// Lost-frame counters of one bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLossMonitor {
    limit: u32,
    consecutive: u32,
    total_lost: u64,
    total: u64,
}

impl Default for FrameLossMonitor {
    fn default() -> FrameLossMonitor {
        FrameLossMonitor::with_limit(FRAME_LOSS_LIMIT)
    }
}

impl FrameLossMonitor {
    /// A monitor that faults at `limit` losses in a row (at least 1).
    pub fn with_limit(limit: u32) -> FrameLossMonitor {
        FrameLossMonitor {
            limit: limit.max(1),
            consecutive: 0,
            total_lost: 0,
            total: 0,
        }
    }

    /// Record one cycle.
    pub fn record(&mut self, received: bool) -> FrameVerdict {
        self.total += 1;
        if received {
            self.consecutive = 0;
            return FrameVerdict::Received;
        }
        self.total_lost += 1;
        self.consecutive = self.consecutive.saturating_add(1);
        if self.consecutive >= self.limit {
            FrameVerdict::Fault {
                consecutive: self.consecutive,
            }
        } else {
            FrameVerdict::Tolerated {
                consecutive: self.consecutive,
            }
        }
    }

    /// Start a new run of losses (after a fault is cleared).
    pub fn clear_run(&mut self) {
        self.consecutive = 0;
    }

    /// Frames lost in a row now.
    pub fn consecutive(&self) -> u32 {
        self.consecutive
    }

    /// Frames lost since start.
    pub fn total_lost(&self) -> u64 {
        self.total_lost
    }

    /// Cycles recorded since start.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The limit in a row.
    pub fn limit(&self) -> u32 {
        self.limit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn losses_under_the_limit_are_tolerated_and_counted() {
        let mut monitor = FrameLossMonitor::default();
        for _ in 0..100 {
            for k in 1..FRAME_LOSS_LIMIT {
                assert_eq!(
                    monitor.record(false),
                    FrameVerdict::Tolerated { consecutive: k }
                );
            }
            assert_eq!(monitor.record(true), FrameVerdict::Received);
        }
        assert_eq!(monitor.total_lost(), 100 * u64::from(FRAME_LOSS_LIMIT - 1));
        assert_eq!(monitor.total(), 100 * u64::from(FRAME_LOSS_LIMIT));
    }

    #[test]
    fn the_limit_in_a_row_is_a_fault() {
        let mut monitor = FrameLossMonitor::with_limit(3);
        monitor.record(false);
        monitor.record(false);
        assert_eq!(
            monitor.record(false),
            FrameVerdict::Fault { consecutive: 3 }
        );
        monitor.clear_run();
        assert_eq!(
            monitor.record(false),
            FrameVerdict::Tolerated { consecutive: 1 }
        );
    }
}
