//! Phase 1: the bare absolute-deadline sleep loop. It does nothing but wake on
//! the same `DeadlineClock` the control loop uses, with the same real-time
//! settings, so its wake latency and missed deadlines are the platform's own.
use super::error::BenchError;
use hdrhistogram::Histogram;
pub use inchworm_daemon::records::latency::latency_histogram;
use inchworm_daemon::rt::deadline_clock::{monotonic_ns, DeadlineClock};
use inchworm_daemon::rt::rt_settings::{self, RtRequest};
use std::time::Duration;

/// Deadlines served and missed by one loop run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeadlineCount {
    /// Wakes (ticks) the loop ran.
    pub ticks: u64,
    /// Deadlines that passed unserved and were skipped.
    pub missed: u64,
}

impl DeadlineCount {
    /// Missed deadlines per deadline that came due (served or missed).
    pub fn missed_rate(&self) -> f64 {
        let due = self.ticks + self.missed;
        if due == 0 {
            0.0
        } else {
            self.missed as f64 / due as f64
        }
    }

    /// `(missed + 1) / (due + 1)`: the missed rate smoothed by one miss, so that two
    /// runs can be compared by ratio even when one of them missed nothing.
    pub fn smoothed_missed_rate(&self) -> f64 {
        (self.missed + 1) as f64 / (self.ticks + self.missed + 1) as f64
    }
}

/// What the bare loop measured.
pub struct BareLoopRun {
    pub wake_latency: Histogram<u64>,
    pub deadlines: DeadlineCount,
    /// The real-time settings the loop thread got, as one line.
    pub realtime: String,
}

/// Runs the bare loop at `rate_hz` for `duration` on a thread of its own.
pub fn run(rate_hz: f64, duration: Duration, rt: RtRequest) -> Result<BareLoopRun, BenchError> {
    let period_ns = (1e9 / rate_hz).round() as u64;
    if period_ns == 0 {
        return Err(BenchError::ZeroPeriod(rate_hz));
    }
    let thread = std::thread::Builder::new()
        .name("bench-bare-loop".into())
        .spawn(move || {
            let realtime = rt_settings::apply(&rt).line();
            let mut wake_latency = latency_histogram();
            let start = monotonic_ns();
            let end = start + duration.as_nanos() as u64;
            let mut clock = DeadlineClock::new(period_ns, start);
            let mut ticks = 0u64;
            loop {
                let wake = clock.wait();
                wake_latency.saturating_record(wake.latency_ns().max(1));
                ticks += 1;
                if wake.woke_ns >= end {
                    break;
                }
            }
            BareLoopRun {
                wake_latency,
                deadlines: DeadlineCount {
                    ticks,
                    missed: clock.missed_deadlines(),
                },
                realtime,
            }
        })
        .map_err(|source| BenchError::Thread {
            thread: "bare loop",
            source,
        })?;
    thread.join().map_err(|_| BenchError::Panicked {
        thread: "bare loop",
    })
}
