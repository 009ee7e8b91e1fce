//! The electromagnet of one arm end, as a timed state machine.
//!
//! - Magnet on with the end inside the capture envelope of a (free) base,
//!   continuously for the settle time: latched to that base.
//! - Magnet on but outside every envelope for the settle time: the attempt is
//!   reported failed (`latch_failed`), not latched. The magnet keeps trying:
//!   should the end still enter an envelope and settle there, it latches and
//!   the flag clears.
//! - Magnet off while latched: released after the release time (it holds
//!   until then; switching it on again within that time keeps the latch).
//!
//! The model is fed the time and which base (if any) currently captures the
//! end ([`crate::capture::capturing_base`]); it has no clock and no geometry.

/// A force and a torque on a latch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatchLoad {
    pub force_n: f64,
    pub torque_nm: f64,
}

impl LatchLoad {
    /// The larger of the two as a fraction of `rating`'s.
    pub fn fraction_of(&self, rating: &LatchLoad) -> f64 {
        (self.force_n / rating.force_n).max(self.torque_nm / rating.torque_nm)
    }

    /// The larger of each component.
    pub fn max(self, other: LatchLoad) -> LatchLoad {
        LatchLoad {
            force_n: self.force_n.max(other.force_n),
            torque_nm: self.torque_nm.max(other.torque_nm),
        }
    }
}

/// What a latch is rated to hold: an electromagnet of about 30 kg-force
/// (a 40 mm holding magnet's rating) and the torque of four joint motors.
/// The physics backend tears a weld beyond exactly these, the hardware stub's
/// magnet holds exactly these at its holding current, and the planner's latch-load
/// rule keeps a margin of them.
pub const LATCH_RATING: LatchLoad = LatchLoad {
    force_n: 300.0,
    torque_nm: 120.0,
};

/// The share of its holding force a worn magnet keeps (the backends' `--inject
/// weak-magnet:end=E`): 0.05, 15 N and 6 N m of [`LATCH_RATING`], above what the arm
/// at rest loads a fresh latch with and below the daemon's hold-test pull.
pub const WEAK_MAGNET_SHARE: f64 = 0.05;

/// Settle and release times of a magnet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MagnetTiming {
    /// Time the end must stay inside an envelope, magnet on, before the latch
    /// is confirmed; also the time after which an attempt outside every
    /// envelope is reported failed (ns).
    pub settle_ns: u64,
    /// Time from magnet off to released (ns).
    pub release_ns: u64,
}

impl MagnetTiming {
    /// Default settle time: 30 ms.
    pub const DEFAULT_SETTLE_NS: u64 = 30_000_000;
    /// Default release time: 10 ms.
    pub const DEFAULT_RELEASE_NS: u64 = 10_000_000;
}

impl Default for MagnetTiming {
    fn default() -> MagnetTiming {
        MagnetTiming {
            settle_ns: Self::DEFAULT_SETTLE_NS,
            release_ns: Self::DEFAULT_RELEASE_NS,
        }
    }
}

/// A latch change reported by [`Electromagnet::update`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LatchChange {
    /// The end is now latched to this base.
    Latched {
        /// Base index.
        base: usize,
    },
    /// The end let go of this base.
    Released {
        /// Base index.
        base: usize,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MagnetPhase {
    Off,
    /// Energised, not latched; `candidate` has captured the end since `since_ns`
    /// (`None`: no base has, since `since_ns`).
    Seeking {
        candidate: Option<usize>,
        since_ns: u64,
    },
    Latched {
        base: usize,
    },
    /// De-energised since `since_ns`, still holding `base`.
    Releasing {
        base: usize,
        since_ns: u64,
    },
}

/// One end's electromagnet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Electromagnet {
    timing: MagnetTiming,
    phase: MagnetPhase,
    latch_failed: bool,
}

impl Electromagnet {
    /// A magnet that is off and holds nothing.
    pub fn off(timing: MagnetTiming) -> Electromagnet {
        Electromagnet {
            timing,
            phase: MagnetPhase::Off,
            latch_failed: false,
        }
    }

    /// A magnet that is on and already latched to `base` (the initial support).
    pub fn latched(timing: MagnetTiming, base: usize) -> Electromagnet {
        Electromagnet {
            timing,
            phase: MagnetPhase::Latched { base },
            latch_failed: false,
        }
    }

    /// The magnet is energised.
    pub fn is_on(&self) -> bool {
        matches!(
            self.phase,
            MagnetPhase::Seeking { .. } | MagnetPhase::Latched { .. }
        )
    }

    /// The base it holds, if latched (including while releasing).
    pub fn latched_base(&self) -> Option<usize> {
        match self.phase {
            MagnetPhase::Latched { base } | MagnetPhase::Releasing { base, .. } => Some(base),
            _ => None,
        }
    }

    /// The last latch attempt failed (see the module docs).
    pub fn latch_failed(&self) -> bool {
        self.latch_failed
    }

    /// Advance to `now_ns` with the magnet commanded `on`, the end currently
    /// captured by `capturing` (a base index, or none). Returns the latch
    /// change this update caused, if any. Call it whenever the command or the
    /// end's pose changes, and at least once per settle time.
    pub fn update(
        &mut self,
        now_ns: u64,
        on: bool,
        capturing: Option<usize>,
    ) -> Option<LatchChange> {
        match self.phase {
            MagnetPhase::Off => {
                if !on {
                    return None;
                }
                self.latch_failed = false;
                self.phase = MagnetPhase::Seeking {
                    candidate: capturing,
                    since_ns: now_ns,
                };
                self.settle(now_ns)
            }
            MagnetPhase::Seeking { candidate, .. } => {
                if !on {
                    self.phase = MagnetPhase::Off;
                    return None;
                }
                if candidate != capturing {
                    self.phase = MagnetPhase::Seeking {
                        candidate: capturing,
                        since_ns: now_ns,
                    };
                }
                self.settle(now_ns)
            }
            MagnetPhase::Latched { base } => {
                if on {
                    return None;
                }
                self.phase = MagnetPhase::Releasing {
                    base,
                    since_ns: now_ns,
                };
                self.release(now_ns)
            }
            MagnetPhase::Releasing { base, .. } => {
                if on {
                    self.phase = MagnetPhase::Latched { base };
                    return None;
                }
                self.release(now_ns)
            }
        }
    }

    /// The hold was torn off by a load beyond the holding force: the base is
    /// let go at once; an energised magnet seeks again from `now_ns`, one
    /// being released is off. Returns the base it held, if any.
    pub fn tear_off(&mut self, now_ns: u64) -> Option<usize> {
        match self.phase {
            MagnetPhase::Latched { base } => {
                self.phase = MagnetPhase::Seeking {
                    candidate: None,
                    since_ns: now_ns,
                };
                Some(base)
            }
            MagnetPhase::Releasing { base, .. } => {
                self.phase = MagnetPhase::Off;
                Some(base)
            }
            _ => None,
        }
    }

    fn settle(&mut self, now_ns: u64) -> Option<LatchChange> {
        let MagnetPhase::Seeking {
            candidate,
            since_ns,
        } = self.phase
        else {
            return None;
        };
        if now_ns.saturating_sub(since_ns) < self.timing.settle_ns {
            return None;
        }
        match candidate {
            Some(base) => {
                self.phase = MagnetPhase::Latched { base };
                self.latch_failed = false;
                Some(LatchChange::Latched { base })
            }
            None => {
                self.latch_failed = true;
                None
            }
        }
    }

    fn release(&mut self, now_ns: u64) -> Option<LatchChange> {
        let MagnetPhase::Releasing { base, since_ns } = self.phase else {
            return None;
        };
        if now_ns.saturating_sub(since_ns) < self.timing.release_ns {
            return None;
        }
        self.phase = MagnetPhase::Off;
        Some(LatchChange::Released { base })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn timing() -> MagnetTiming {
        MagnetTiming {
            settle_ns: 30 * MS,
            release_ns: 10 * MS,
        }
    }

    #[test]
    fn magnet_on_inside_an_envelope_latches_only_after_the_settle_time() {
        let mut magnet = Electromagnet::off(timing());
        assert_eq!(magnet.update(0, true, Some(2)), None);
        assert_eq!(magnet.update(29 * MS, true, Some(2)), None);
        assert_eq!(magnet.latched_base(), None);
        assert_eq!(
            magnet.update(30 * MS, true, Some(2)),
            Some(LatchChange::Latched { base: 2 })
        );
        assert_eq!(magnet.latched_base(), Some(2));
        assert!(!magnet.latch_failed());
    }

    #[test]
    fn leaving_the_envelope_while_settling_restarts_the_settle_time() {
        let mut magnet = Electromagnet::off(timing());
        magnet.update(0, true, Some(1));
        magnet.update(20 * MS, true, None);
        magnet.update(25 * MS, true, Some(1));
        assert_eq!(magnet.update(50 * MS, true, Some(1)), None);
        assert_eq!(
            magnet.update(55 * MS, true, Some(1)),
            Some(LatchChange::Latched { base: 1 })
        );
    }

    #[test]
    fn magnet_on_outside_every_envelope_reports_a_failed_latch() {
        let mut magnet = Electromagnet::off(timing());
        magnet.update(0, true, None);
        assert!(!magnet.latch_failed());
        magnet.update(30 * MS, true, None);
        assert!(magnet.latch_failed());
        assert_eq!(magnet.latched_base(), None);
        assert!(magnet.is_on());
    }

    #[test]
    fn a_new_attempt_clears_the_failed_flag() {
        let mut magnet = Electromagnet::off(timing());
        magnet.update(0, true, None);
        magnet.update(30 * MS, true, None);
        magnet.update(31 * MS, false, None);
        assert!(
            magnet.latch_failed(),
            "the last attempt stays reported while the magnet is off"
        );
        magnet.update(32 * MS, true, Some(0));
        assert!(!magnet.latch_failed());
    }

    #[test]
    fn a_failed_attempt_still_latches_if_the_end_then_settles_inside() {
        let mut magnet = Electromagnet::off(timing());
        magnet.update(0, true, None);
        magnet.update(40 * MS, true, None);
        assert!(magnet.latch_failed());
        magnet.update(41 * MS, true, Some(3));
        assert_eq!(
            magnet.update(71 * MS, true, Some(3)),
            Some(LatchChange::Latched { base: 3 })
        );
        assert!(!magnet.latch_failed());
    }

    #[test]
    fn magnet_off_releases_after_the_release_time() {
        let mut magnet = Electromagnet::latched(timing(), 0);
        assert_eq!(magnet.update(0, false, Some(0)), None);
        assert_eq!(
            magnet.latched_base(),
            Some(0),
            "still holding while releasing"
        );
        assert!(!magnet.is_on());
        assert_eq!(
            magnet.update(10 * MS, false, Some(0)),
            Some(LatchChange::Released { base: 0 })
        );
        assert_eq!(magnet.latched_base(), None);
    }

    #[test]
    fn switching_back_on_while_releasing_keeps_the_latch() {
        let mut magnet = Electromagnet::latched(timing(), 4);
        magnet.update(0, false, None);
        assert_eq!(magnet.update(5 * MS, true, None), None);
        assert_eq!(magnet.update(50 * MS, true, None), None);
        assert_eq!(magnet.latched_base(), Some(4));
    }

    #[test]
    fn a_latched_magnet_ignores_the_envelope() {
        let mut magnet = Electromagnet::latched(timing(), 1);
        assert_eq!(magnet.update(100 * MS, true, None), None);
        assert_eq!(magnet.latched_base(), Some(1));
    }

    #[test]
    fn a_torn_off_latch_lets_go_at_once_and_an_energised_magnet_seeks_again() {
        let mut magnet = Electromagnet::latched(timing(), 2);
        assert_eq!(magnet.tear_off(5 * MS), Some(2));
        assert_eq!(magnet.latched_base(), None);
        assert!(magnet.is_on(), "still energised");
        assert_eq!(
            magnet.update(20 * MS, true, Some(2)),
            None,
            "settling again"
        );
        assert_eq!(
            magnet.update(50 * MS, true, Some(2)),
            Some(LatchChange::Latched { base: 2 })
        );
        let mut releasing = Electromagnet::latched(timing(), 1);
        releasing.update(0, false, None);
        assert_eq!(releasing.tear_off(MS), Some(1));
        assert!(!releasing.is_on());
        assert_eq!(releasing.tear_off(2 * MS), None, "nothing left to tear");
    }

    #[test]
    fn zero_settle_time_latches_on_the_first_update() {
        let mut magnet = Electromagnet::off(MagnetTiming {
            settle_ns: 0,
            release_ns: 0,
        });
        assert_eq!(
            magnet.update(7, true, Some(0)),
            Some(LatchChange::Latched { base: 0 })
        );
        assert_eq!(
            magnet.update(8, false, Some(0)),
            Some(LatchChange::Released { base: 0 })
        );
    }
}
