//! The one clock every part stamps messages with.

/// Nanoseconds of `CLOCK_MONOTONIC` since an arbitrary start (boot, on Linux).
///
/// The same clock in every process on one machine, so a `sent_ns` stamped by one process
/// can be subtracted from a `received_ns` stamped by another.
///
/// Real-time safe: one `clock_gettime` call (a vDSO call on Linux), no allocation, no lock.
pub fn monotonic_ns() -> u64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec; CLOCK_MONOTONIC always exists on the
    // platforms iceoryx2 supports, so the call cannot fail with these arguments.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) failed");
    (now.tv_sec as u64) * 1_000_000_000 + now.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_never_goes_back() {
        let first = monotonic_ns();
        let second = monotonic_ns();
        assert!(first > 0);
        assert!(second >= first);
    }
}
