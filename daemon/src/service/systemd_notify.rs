//! systemd readiness and watchdog (sd_notify(3), through the `sd-notify` crate), told
//! from the command thread, never the loop: `READY=1` once the loop runs with a live
//! backend, `WATCHDOG=1` every half `WATCHDOG_USEC` only while the loop keeps its
//! deadlines, `STOPPING=1` when armd shuts down, and a `STATUS=` line for
//! `systemctl status` at each change. Without `NOTIFY_SOCKET` in the environment
//! (armd not started by systemd) nothing is sent.
//!
//! The decision ([`Watch::observe`]) is kept apart from the sending so that it is tested
//! on its own; [`Notifier`] sends what it decides.
use crate::r#loop::goals_and_state::LoopSnapshot;
use sd_notify::NotifyState;
use std::time::{Duration, Instant};

/// The share of the loop's ticks since the last ping that may have missed their
/// deadline for the watchdog to be pinged again: a loop that misses more than one
/// tick in ten, or ticks fewer than nine in ten of the periods the wall clock says
/// have passed (a stalled loop whose snapshot is stale has counted no misses yet),
/// is not keeping its rate, and systemd should know (and, with `WatchdogSec=`,
/// restart it). A loop that stops ticking is never pinged.
pub const WATCHDOG_MISSED_SHARE: f64 = 0.1;

/// What armd tells systemd next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Notice {
    /// The loop runs and the backend answers: `READY=1`.
    Ready,
    /// The loop kept its deadlines since the last ping: `WATCHDOG=1`.
    Alive,
    /// The loop did not keep them (or did not tick): no ping, and a `STATUS=` line.
    Late { ticks: u64, missed: u64 },
}

/// What the rule reads of a loop snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pulse {
    pub tick: u64,
    pub missed_deadlines: u64,
    pub backend_alive: bool,
}

impl From<&LoopSnapshot> for Pulse {
    fn from(s: &LoopSnapshot) -> Pulse {
        Pulse {
            tick: s.tick,
            missed_deadlines: s.missed_deadlines,
            backend_alive: s.backend_alive,
        }
    }
}

/// The readiness and watchdog rule over the loop's snapshots.
#[derive(Debug, Clone)]
pub struct Watch {
    ready: bool,
    /// Half the watchdog's timeout, when systemd set one.
    ping_every: Option<Duration>,
    /// The loop's rate (Hz): how many ticks a span of wall time should hold.
    rate_hz: f64,
    /// When and at which (tick, missed deadlines) the last ping was decided.
    last: Option<(Instant, u64, u64)>,
}

impl Watch {
    /// `watchdog`: the timeout systemd gave (`WATCHDOG_USEC`), if any; `rate_hz`: the loop's.
    pub fn new(watchdog: Option<Duration>, rate_hz: f64) -> Watch {
        Watch {
            ready: false,
            ping_every: watchdog.map(|w| w / 2),
            rate_hz,
            last: None,
        }
    }

    /// What to tell systemd now that the loop's newest snapshot says `s`.
    pub fn observe(&mut self, s: Pulse, now: Instant) -> Option<Notice> {
        if !self.ready {
            if !s.backend_alive {
                return None;
            }
            self.ready = true;
            self.last = Some((now, s.tick, s.missed_deadlines));
            return Some(Notice::Ready);
        }
        let every = self.ping_every?;
        let (at, tick, missed) = self.last?;
        let elapsed = now.duration_since(at);
        if elapsed < every {
            return None;
        }
        let expected = elapsed.as_secs_f64() * self.rate_hz;
        let ticks = s.tick.saturating_sub(tick);
        let missed = s.missed_deadlines.saturating_sub(missed);
        self.last = Some((now, s.tick, s.missed_deadlines));
        let kept = (missed as f64) <= WATCHDOG_MISSED_SHARE * ticks as f64
            && ticks as f64 >= (1.0 - WATCHDOG_MISSED_SHARE) * expected;
        if ticks > 0 && kept {
            Some(Notice::Alive)
        } else {
            Some(Notice::Late { ticks, missed })
        }
    }
}

/// Sends the [`Watch`]'s notices to systemd's socket.
pub struct Notifier {
    watch: Watch,
    enabled: bool,
    /// A late loop was told in `STATUS=` since the last ping (once per lapse).
    late_told: bool,
}

impl Notifier {
    /// From armd's environment (`NOTIFY_SOCKET`, `WATCHDOG_USEC`, `WATCHDOG_PID`).
    pub fn from_env(rate_hz: f64) -> Notifier {
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        let notifier = Notifier {
            watch: Watch::new(sd_notify::watchdog_enabled(), rate_hz),
            enabled,
            late_told: false,
        };
        notifier.send(&[NotifyState::Status(
            "loop starting; waiting for the backend's first feedback",
        )]);
        notifier
    }

    /// Tells systemd what the snapshot `s` calls for.
    pub fn observe(&mut self, s: &LoopSnapshot) {
        if !self.enabled {
            return;
        }
        match self.watch.observe(Pulse::from(s), Instant::now()) {
            None => {}
            Some(Notice::Ready) => self.send(&[
                NotifyState::Ready,
                NotifyState::Status("loop running; backend live"),
            ]),
            Some(Notice::Alive) => {
                self.late_told = false;
                self.send(&[NotifyState::Watchdog]);
            }
            Some(Notice::Late { ticks, missed }) if !self.late_told => {
                self.late_told = true;
                let line = format!(
                    "watchdog not pinged: the loop ran {ticks} ticks and missed {missed} deadlines since the last ping"
                );
                self.send(&[NotifyState::Status(&line)]);
            }
            Some(Notice::Late { .. }) => {}
        }
    }

    /// armd is shutting down: `STOPPING=1`.
    pub fn stopping(&self) {
        self.send(&[
            NotifyState::Stopping,
            NotifyState::Status("stopping: the arm decelerates to a hold"),
        ]);
    }

    fn send(&self, states: &[NotifyState]) {
        if self.enabled {
            // Telling systemd is best effort: a socket that went away must not stop armd.
            let _ = sd_notify::notify(states);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot(tick: u64, missed: u64, alive: bool) -> Pulse {
        Pulse {
            tick,
            missed_deadlines: missed,
            backend_alive: alive,
        }
    }

    #[test]
    fn ready_only_once_the_backend_answers_and_only_once() {
        let mut w = Watch::new(None, 1000.0);
        let t = Instant::now();
        assert_eq!(w.observe(snapshot(10, 0, false), t), None);
        assert_eq!(w.observe(snapshot(20, 0, true), t), Some(Notice::Ready));
        assert_eq!(w.observe(snapshot(30, 0, true), t), None);
        // Without a watchdog nothing more is ever said.
        let later = t + Duration::from_secs(60);
        assert_eq!(w.observe(snapshot(60_000, 0, true), later), None);
    }

    #[test]
    fn the_watchdog_is_pinged_every_half_timeout_only_while_deadlines_are_kept() {
        let mut w = Watch::new(Some(Duration::from_millis(200)), 1000.0);
        let t = Instant::now();
        let at = |ms: u64| t + Duration::from_millis(ms);
        assert_eq!(w.observe(snapshot(0, 0, true), at(0)), Some(Notice::Ready));
        assert_eq!(
            w.observe(snapshot(50, 0, true), at(50)),
            None,
            "not due yet"
        );
        // 100 ticks, 10 missed: one in ten is still kept.
        assert_eq!(
            w.observe(snapshot(100, 10, true), at(100)),
            Some(Notice::Alive)
        );
        // 100 more ticks, 11 more missed: beyond one in ten.
        assert_eq!(
            w.observe(snapshot(200, 21, true), at(200)),
            Some(Notice::Late {
                ticks: 100,
                missed: 11
            })
        );
        // A loop that stopped ticking is never pinged.
        assert_eq!(
            w.observe(snapshot(200, 21, true), at(300)),
            Some(Notice::Late {
                ticks: 0,
                missed: 0
            })
        );
        // It recovers: pinged again.
        assert_eq!(
            w.observe(snapshot(300, 21, true), at(400)),
            Some(Notice::Alive)
        );
        // A snapshot from before a stall: 50 ticks in 500 ms and no miss counted yet.
        assert_eq!(
            w.observe(snapshot(350, 21, true), at(900)),
            Some(Notice::Late {
                ticks: 50,
                missed: 0
            })
        );
    }
}
