//! The emergency-stop tests' shared moves: an estop sent the moment the status shows
//! a state (over iceoryx2, not through armctl, so no process start delays it), and the
//! release and reset that clear it.
use crate::{assert_succeeded, Station};
use inchworm_protocol::{Command, CommandClient, Node, Status, TopicSubscriber, CALL_TIMEOUT};
use std::time::{Duration, Instant};

/// Sends the emergency stop the moment the daemon's status meets `when` (status comes
/// every 10 ms), asserts it was accepted and returns that status; fails naming `what`
/// once `limit` has passed without it.
pub fn estop_when(
    instance: &str,
    limit: Duration,
    what: &str,
    when: impl Fn(&Status) -> bool,
) -> Status {
    let node = Node::open_named(instance, "estop-test").expect("node");
    let client = CommandClient::open(&node).expect("command client");
    let status = TopicSubscriber::<Status>::open(&node).expect("status subscriber");
    let start = Instant::now();
    loop {
        if let Ok(Some(s)) = status.latest() {
            if when(&s) {
                let r = client
                    .call(&Command::emergency_stop(), CALL_TIMEOUT)
                    .expect("estop answered");
                assert!(r.is_accepted(), "estop refused: {}", r.reason);
                return s;
            }
        }
        assert!(start.elapsed() < limit, "the status never showed {what}");
        std::thread::sleep(Duration::from_micros(500));
    }
}

/// `armctl estop --release`, then `armctl reset`: both must succeed.
pub fn release_and_reset(station: &Station, limit: Duration) {
    assert_succeeded(
        &station.armctl(&["estop", "--release"], limit),
        "estop --release",
    );
    assert_succeeded(&station.armctl(&["reset"], limit), "reset");
}
