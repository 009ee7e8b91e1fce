//! The one conversion of a wait's timeout into what iceoryx2's listeners are handed.
//!
//! iceoryx2 0.10 turns a listener's timeout into a `timeval` of whole microseconds
//! (`SO_RCVTIMEO`), and a `timeval` of `{0, 0}` means "block forever". A remaining time
//! under a microsecond (the tail of every deadline loop) would therefore never return.
//! Every timed wait in [`ports`](crate::ports) goes through [`listener_timeout`].
use std::time::Duration;

/// The timeout to hand iceoryx2 for a wait of at most `timeout`, or `None` when the wait
/// must not block at all (a zero timeout: poll instead).
///
/// Rounds up to whole microseconds, so the result is never read as "forever" and never
/// shorter than asked; the kernel may still sleep up to its timer tick longer.
pub fn listener_timeout(timeout: Duration) -> Option<Duration> {
    if timeout.is_zero() {
        return None;
    }
    let micros = timeout.as_nanos().div_ceil(1_000);
    let micros = u64::try_from(micros).unwrap_or(u64::MAX);
    Some(Duration::from_micros(micros))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What iceoryx2 makes of a duration (`AsTimeval`): whole seconds and microseconds.
    fn as_timeval(d: Duration) -> (u64, u32) {
        (d.as_secs(), d.subsec_micros())
    }

    #[test]
    fn a_zero_timeout_polls_instead_of_blocking() {
        assert_eq!(listener_timeout(Duration::ZERO), None);
    }

    #[test]
    fn no_positive_timeout_becomes_the_forever_timeval() {
        for ns in [1, 2, 500, 999, 1_000, 1_001, 1_999_999_999, 2_000_000_000] {
            let asked = Duration::from_nanos(ns);
            let handed = listener_timeout(asked).expect("a positive timeout blocks");
            assert_ne!(as_timeval(handed), (0, 0), "{ns} ns became forever");
            assert!(handed >= asked, "{ns} ns was shortened to {handed:?}");
            assert!(
                handed - asked < Duration::from_micros(1),
                "{ns} ns: {handed:?}"
            );
        }
    }

    #[test]
    fn whole_microseconds_pass_unchanged() {
        let d = Duration::from_micros(1_234);
        assert_eq!(listener_timeout(d), Some(d));
    }
}
