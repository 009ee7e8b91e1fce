//! The loop's wait for the feedback of the setpoint it just sent: asleep until a
//! publisher notifies the feedback topic's ready event or a deadline on
//! CLOCK_MONOTONIC comes, whichever is first. Never a fixed poll interval.
//!
//! iceoryx2 0.10's own timed waits cannot carry a deadline a fraction of a millisecond
//! away: `Listener::timed_wait` is a socket receive timeout (`SO_RCVTIMEO`), which the
//! kernel keeps in jiffies (4 ms on this kernel), and a `WaitSet` sleeps in `epoll_wait`,
//! whose timeout is whole milliseconds, and collects the woken descriptors into a new
//! `Vec` on every wait (`examples/wake_sources.rs` measures all three). Both wait on the
//! listener's descriptor; this waits on that descriptor with `ppoll`, whose timeout is a
//! high-resolution timer in nanoseconds, like the `clock_nanosleep` of
//! [`deadline_clock`](crate::rt::deadline_clock). Written against libc as that one is: one
//! system call, nothing to wrap. No allocation, no lock.
use crate::rt::deadline_clock::monotonic_ns;
use std::os::fd::RawFd;

/// Why [`wait_ready_until`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Woke {
    /// The descriptor turned readable (a notify arrived, or one was already pending).
    Ready,
    /// The deadline came first.
    Deadline,
    /// `ppoll` failed, or reported the descriptor itself broken (closed: `EBADF`); the
    /// caller goes on as on a deadline instead of waking at once again and again.
    Failed(i32),
}

/// Sleeps until `fd` is readable or CLOCK_MONOTONIC reaches `deadline_ns`, retrying on
/// signals with the time then left. Returns at once when the deadline has passed.
pub fn wait_ready_until(fd: RawFd, deadline_ns: u64) -> Woke {
    loop {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        if left == 0 {
            return Woke::Deadline;
        }
        let timeout = libc::timespec {
            tv_sec: (left / 1_000_000_000) as libc::time_t,
            tv_nsec: (left % 1_000_000_000) as libc::c_long,
        };
        let mut watched = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one pollfd we own, a timespec we own, no signal mask.
        let rc = unsafe { libc::ppoll(&mut watched, 1, &timeout, core::ptr::null()) };
        match rc {
            0 => return Woke::Deadline,
            n if n > 0 && watched.revents & (libc::POLLNVAL | libc::POLLERR) != 0 => {
                return Woke::Failed(libc::EBADF)
            }
            n if n > 0 => return Woke::Ready,
            _ => {
                let errno = std::io::Error::last_os_error().raw_os_error().unwrap_or(0);
                if errno != libc::EINTR {
                    return Woke::Failed(errno);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pipe() -> (RawFd, RawFd) {
        let mut fds = [0; 2];
        // SAFETY: a two-element array for pipe(2) to fill.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        (fds[0], fds[1])
    }

    fn close(fd: RawFd) {
        // SAFETY: a descriptor this test opened.
        unsafe { libc::close(fd) };
    }

    #[test]
    fn a_quiet_descriptor_waits_until_the_deadline() {
        let (read, write) = pipe();
        let deadline = monotonic_ns() + 2_000_000;
        assert_eq!(wait_ready_until(read, deadline), Woke::Deadline);
        assert!(monotonic_ns() >= deadline);
        close(read);
        close(write);
    }

    #[test]
    fn a_readable_descriptor_wakes_the_wait_before_its_deadline() {
        let (read, write) = pipe();
        // SAFETY: one byte from a buffer we own into the pipe we opened.
        assert_eq!(unsafe { libc::write(write, [1u8].as_ptr().cast(), 1) }, 1);
        let deadline = monotonic_ns() + 10_000_000_000;
        assert_eq!(wait_ready_until(read, deadline), Woke::Ready);
        assert!(monotonic_ns() < deadline);
        close(read);
        close(write);
    }

    #[test]
    fn a_passed_deadline_returns_without_waiting() {
        let (read, write) = pipe();
        assert_eq!(wait_ready_until(read, 0), Woke::Deadline);
        close(read);
        close(write);
    }

    #[test]
    fn a_closed_descriptor_is_reported_not_waited_on() {
        let (read, write) = pipe();
        close(read);
        close(write);
        let deadline = monotonic_ns() + 10_000_000_000;
        // poll(2) reports a closed descriptor as an event (POLLNVAL), not as readable.
        assert_eq!(wait_ready_until(read, deadline), Woke::Failed(libc::EBADF));
        assert!(monotonic_ns() < deadline);
    }
}
