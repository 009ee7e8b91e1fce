//! Regression: a wait handed less than a microsecond must still return. iceoryx2 0.10 turns a
//! listener timeout into whole microseconds, and `{0, 0}` blocks forever; an idle armsim froze
//! in `TopicSubscriber::wait_for` with such a tail. Each wait runs on a thread of its own and
//! the test fails (instead of hanging) when one does not come back.
use std::sync::mpsc;
use std::thread;
use std::time::Duration;

use inchworm_protocol::{CommandServer, EventListener, Node, Setpoint, TopicSubscriber};

/// Generous bound so that a broken wait fails the test; never a timing claim.
const PATIENCE: Duration = Duration::from_secs(20);

fn instance(test: &str) -> String {
    format!("inchworm-test-{}-{test}", std::process::id())
}

/// Runs `wait` on its own thread and fails if it has not returned within [`PATIENCE`].
fn returns(what: &str, wait: impl FnOnce() + Send + 'static) {
    let (done_tx, done_rx) = mpsc::channel();
    thread::spawn(move || {
        wait();
        let _ = done_tx.send(());
    });
    done_rx
        .recv_timeout(PATIENCE)
        .unwrap_or_else(|_| panic!("{what} never returned"));
}

/// Timeouts under a microsecond, handed straight to the listener by the event and request
/// waits: every one of them was `{0, 0}` (forever) before the fix.
fn tiny_timeouts() -> impl Iterator<Item = Duration> {
    (0..1_000u64).step_by(7).map(Duration::from_nanos)
}

/// Timeouts a few microseconds long in steps of 20 ns: `wait_for` spends some of each on its
/// first poll, so for some of them what is left for the listener is under a microsecond.
fn timeouts_leaving_a_tiny_tail() -> impl Iterator<Item = Duration> {
    (0..20_000u64).step_by(20).map(Duration::from_nanos)
}

#[test]
fn a_topic_wait_with_less_than_a_microsecond_left_returns() {
    let name = instance("tiny_topic_wait");
    returns("TopicSubscriber::wait", move || {
        inchworm_protocol::set_log_level_quiet();
        let node = Node::open(&name).unwrap();
        let subscriber = TopicSubscriber::<Setpoint>::open(&node).unwrap();
        assert!(
            subscriber.has_ready_event(),
            "the wait must sleep on the event"
        );
        for timeout in tiny_timeouts() {
            assert_eq!(subscriber.wait_latest(timeout).unwrap(), None);
        }
        for timeout in timeouts_leaving_a_tiny_tail() {
            assert_eq!(subscriber.wait(timeout).unwrap(), None);
        }
    });
}

#[test]
fn an_event_wait_with_less_than_a_microsecond_returns() {
    let name = instance("tiny_event_wait");
    returns("EventListener::timed_wait", move || {
        let node = Node::open(&name).unwrap();
        let listener = EventListener::open(&node).unwrap();
        for timeout in tiny_timeouts() {
            assert_eq!(listener.timed_wait(timeout).unwrap(), None);
        }
    });
}

#[test]
fn a_request_wait_with_less_than_a_microsecond_returns() {
    let name = instance("tiny_request_wait");
    returns("CommandServer::wait_for_requests", move || {
        let node = Node::open(&name).unwrap();
        let server = CommandServer::open(&node).unwrap();
        for timeout in tiny_timeouts() {
            assert!(!server.wait_for_requests(timeout).unwrap());
        }
    });
}
