//! Absolute, fixed deadlines on CLOCK_MONOTONIC (`clock_nanosleep` with
//! `TIMER_ABSTIME`). A late wake is counted and the deadlines it missed are
//! skipped, never replayed in a burst.

/// Now on CLOCK_MONOTONIC (ns): the clock every timestamp on the wire uses.
pub use inchworm_protocol::monotonic_ns;

/// Sleeps until `deadline_ns` on CLOCK_MONOTONIC, retrying on signals.
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: plain syscall on a timespec we own; no remaining-time pointer with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// What one wake-up looked like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// The deadline this wake served.
    pub deadline_ns: u64,
    /// When the thread actually ran again.
    pub woke_ns: u64,
    /// Whole periods that passed unserved and were skipped.
    pub skipped: u64,
}

impl Wake {
    pub fn latency_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.deadline_ns)
    }
}

/// A fixed-period schedule of absolute deadlines.
#[derive(Debug, Clone)]
pub struct DeadlineClock {
    period_ns: u64,
    next_deadline_ns: u64,
    missed_deadlines: u64,
    late_wakes: u64,
}

impl DeadlineClock {
    /// The first deadline is one period after `start_ns`.
    pub fn new(period_ns: u64, start_ns: u64) -> DeadlineClock {
        assert!(period_ns > 0, "period must be positive");
        DeadlineClock {
            period_ns,
            next_deadline_ns: start_ns + period_ns,
            missed_deadlines: 0,
            late_wakes: 0,
        }
    }

    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    pub fn next_deadline_ns(&self) -> u64 {
        self.next_deadline_ns
    }

    /// Deadlines that passed while the thread was not running.
    pub fn missed_deadlines(&self) -> u64 {
        self.missed_deadlines
    }

    /// Wakes that came after the following deadline had already passed.
    pub fn late_wakes(&self) -> u64 {
        self.late_wakes
    }

    /// Sleeps to the next deadline and schedules the one after it.
    pub fn wait(&mut self) -> Wake {
        sleep_until(self.next_deadline_ns);
        let woke_ns = monotonic_ns();
        self.account(woke_ns)
    }

    /// Books a wake at `woke_ns` against the pending deadline (the pure part of `wait`).
    pub fn account(&mut self, woke_ns: u64) -> Wake {
        let deadline_ns = self.next_deadline_ns;
        let behind = woke_ns.saturating_sub(deadline_ns) / self.period_ns;
        if behind > 0 {
            self.late_wakes += 1;
            self.missed_deadlines += behind;
        }
        self.next_deadline_ns = deadline_ns + (behind + 1) * self.period_ns;
        Wake {
            deadline_ns,
            woke_ns,
            skipped: behind,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_on_time_wake_schedules_the_next_period() {
        let mut c = DeadlineClock::new(1_000, 0);
        let w = c.account(1_010);
        assert_eq!(w.deadline_ns, 1_000);
        assert_eq!(w.latency_ns(), 10);
        assert_eq!(w.skipped, 0);
        assert_eq!(c.next_deadline_ns(), 2_000);
        assert_eq!(c.missed_deadlines(), 0);
    }

    #[test]
    fn a_stall_skips_missed_deadlines_instead_of_replaying_them() {
        let mut c = DeadlineClock::new(1_000, 0);
        // Woke 3.5 periods after the deadline at 1000: deadlines 2000, 3000, 4000 passed.
        let w = c.account(4_500);
        assert_eq!(w.skipped, 3);
        assert_eq!(c.missed_deadlines(), 3);
        assert_eq!(c.late_wakes(), 1);
        // The next deadline is in the future, not one of the missed ones.
        assert_eq!(c.next_deadline_ns(), 5_000);
        assert!(c.next_deadline_ns() > 4_500);
    }

    #[test]
    fn sleeping_reaches_the_deadline() {
        let start = monotonic_ns();
        let mut c = DeadlineClock::new(200_000, start);
        let w = c.wait();
        assert!(w.woke_ns >= w.deadline_ns);
    }
}
