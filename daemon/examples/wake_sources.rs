//! Which wait can carry the loop's deadlines: each candidate sleeps to the same
//! schedule of absolute deadlines (default 10 kHz) on the loop's real-time settings,
//! one after another in one run, against `clock_nanosleep` (the baseline). Nothing
//! notifies, so every wake is the deadline's. Prints wake latency (woke minus deadline)
//! p50/p99/max, missed deadlines, allocations per wait on the waiting thread, and the
//! ratios to the baseline.
//!
//! - `clock_nanosleep`: what the loop's tick sleeps in (`DeadlineClock::wait`);
//! - `ppoll listener fd`: the loop's feedback wait (`feedback_wait`) on a quiet topic;
//! - `timerfd + ppoll`: the tick deadline as a timer beside the listener in one `ppoll`;
//! - `Listener::timed_wait`: iceoryx2's timed wait (a socket receive timeout);
//! - `WaitSet interval`: an iceoryx2 WaitSet waking on `attach_interval(period)`.
//!
//! `cargo run --release -p inchworm-daemon --example wake_sources -- [HZ] [SECS]`
use hdrhistogram::Histogram;
use iceoryx2::prelude::{ipc, CallbackProgression, WaitSetBuilder};
use inchworm_daemon::r#loop::feedback_wait::wait_ready_until;
use inchworm_daemon::records::latency::latency_histogram;
use inchworm_daemon::rt::deadline_clock::{monotonic_ns, sleep_until, DeadlineClock};
use inchworm_daemon::rt::rt_allocator::{self, PoolingAllocator};
use inchworm_daemon::rt::rt_settings::{self, RtRequest};
use inchworm_protocol::{Feedback, Node, TopicSubscriber};
use std::time::Duration;

#[global_allocator]
static ALLOCATOR: PoolingAllocator = PoolingAllocator;

struct Result {
    name: &'static str,
    wakes: Histogram<u64>,
    missed: u64,
    allocs_per_wait: f64,
}

/// Runs `wait(deadline)` against a fresh schedule for `secs` and books every wake.
fn measure(name: &'static str, period_ns: u64, secs: f64, mut wait: impl FnMut(u64)) -> Result {
    let pool = rt_allocator::serve_this_thread_from_pool(1024);
    let mut clock = DeadlineClock::new(period_ns, monotonic_ns());
    let mut wakes = latency_histogram();
    let end = monotonic_ns() + (secs * 1e9) as u64;
    // A few waits first, so that lazily made state is not counted as per-wait cost.
    for _ in 0..10 {
        wait(clock.next_deadline_ns());
        clock.account(monotonic_ns());
    }
    let before = pool.map(|p| p.counts());
    let mut waits = 0u64;
    let missed_before = clock.missed_deadlines();
    while monotonic_ns() < end {
        wait(clock.next_deadline_ns());
        let wake = clock.account(monotonic_ns());
        wakes.saturating_record(wake.latency_ns().max(1));
        waits += 1;
    }
    let allocs = match (pool, before) {
        (Some(p), Some(b)) => {
            let c = p.counts().since(&b);
            (c.system_allocs + c.pool_allocs) as f64 / waits.max(1) as f64
        }
        _ => f64::NAN,
    };
    Result {
        name,
        wakes,
        missed: clock.missed_deadlines() - missed_before,
        allocs_per_wait: allocs,
    }
}

/// A CLOCK_MONOTONIC timerfd armed at an absolute deadline.
struct Timer(i32);

impl Timer {
    fn new() -> Timer {
        // SAFETY: plain syscall, checked below.
        let fd = unsafe { libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_CLOEXEC) };
        assert!(fd >= 0, "timerfd_create");
        Timer(fd)
    }

    fn arm(&self, deadline_ns: u64) {
        let spec = libc::itimerspec {
            it_interval: libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            },
            it_value: libc::timespec {
                tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
            },
        };
        // SAFETY: a timer we own and a spec we own.
        let rc = unsafe {
            libc::timerfd_settime(self.0, libc::TFD_TIMER_ABSTIME, &spec, std::ptr::null_mut())
        };
        assert_eq!(rc, 0, "timerfd_settime");
    }

    /// Sleeps in `ppoll` on the timer and `other` until the timer fires; reads it.
    fn wait_beside(&self, other: i32) {
        let mut fds = [
            libc::pollfd {
                fd: self.0,
                events: libc::POLLIN,
                revents: 0,
            },
            libc::pollfd {
                fd: other,
                events: libc::POLLIN,
                revents: 0,
            },
        ];
        loop {
            // SAFETY: two pollfds we own; no timeout, no signal mask.
            let rc =
                unsafe { libc::ppoll(fds.as_mut_ptr(), 2, std::ptr::null(), std::ptr::null()) };
            if rc > 0 && fds[0].revents & libc::POLLIN != 0 {
                break;
            }
        }
        let mut expirations = 0u64;
        // SAFETY: eight bytes into a u64 we own.
        unsafe { libc::read(self.0, (&mut expirations as *mut u64).cast(), 8) };
    }
}

fn us(v: u64) -> f64 {
    v as f64 / 1e3
}

fn main() {
    let mut args = std::env::args().skip(1);
    let hz: f64 = args.next().map_or(10_000.0, |a| a.parse().expect("HZ"));
    let secs: f64 = args.next().map_or(2.0, |a| a.parse().expect("SECS"));
    let period_ns = (1e9 / hz).round() as u64;
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("wake-sources-{}", std::process::id());
    let node = Node::open(&instance).expect("node");
    let feedback = TopicSubscriber::<Feedback>::open(&node).expect("feedback topic");
    let fd = feedback
        .ready_descriptor()
        .expect("feedback has a ready event");
    let rt = rt_settings::apply(&RtRequest::default());
    println!("wake sources at {hz} Hz, {secs} s each; {}", rt.line());

    let mut results = Vec::new();
    for round in 0..2 {
        results.push(measure("clock_nanosleep", period_ns, secs, sleep_until));
        results.push(measure("ppoll listener fd", period_ns, secs, |d| {
            wait_ready_until(fd, d);
        }));
        let timer = Timer::new();
        results.push(measure("timerfd + ppoll", period_ns, secs, |d| {
            timer.arm(d);
            timer.wait_beside(fd);
        }));
        // SAFETY: the timer's own descriptor, closed once.
        unsafe { libc::close(timer.0) };
        if round == 0 {
            results.push(measure(
                "Listener::timed_wait",
                period_ns,
                secs / 4.0,
                |d| {
                    let left = d.saturating_sub(monotonic_ns());
                    if left > 0 {
                        let _ = feedback.wait(Duration::from_nanos(left));
                    }
                },
            ));
            let waitset = WaitSetBuilder::new()
                .create::<ipc::Service>()
                .expect("waitset");
            let _interval = waitset
                .attach_interval(Duration::from_nanos(period_ns))
                .expect("interval");
            results.push(measure("WaitSet interval", period_ns, secs / 4.0, |_| {
                let _ = waitset.wait_and_process_once(|_| CallbackProgression::Continue);
            }));
        }
    }

    let base = &results[0];
    let (b50, b99) = (
        base.wakes.value_at_quantile(0.5).max(1),
        base.wakes.value_at_quantile(0.99).max(1),
    );
    println!(
        "{:<22} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>10}",
        "wait", "wakes", "p50 us", "p99 us", "max us", "missed", "p50 x", "p99 x", "allocs/wait"
    );
    for r in &results {
        let (p50, p99) = (
            r.wakes.value_at_quantile(0.5),
            r.wakes.value_at_quantile(0.99),
        );
        println!(
            "{:<22} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>8} {:>8.2} {:>8.2} {:>10.2}",
            r.name,
            r.wakes.len(),
            us(p50),
            us(p99),
            us(r.wakes.max()),
            r.missed,
            p50 as f64 / b50 as f64,
            p99 as f64 / b99 as f64,
            r.allocs_per_wait
        );
    }
}
