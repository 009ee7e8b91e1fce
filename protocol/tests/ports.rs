//! The ports over real iceoryx2, inside one process. Every test runs under its own
//! instance name, so tests running at once (and other runs) never meet.
use std::sync::mpsc;
use std::thread;
use std::time::Duration;

use inchworm_protocol::{
    AbortCause, CallError, Command, CommandClient, CommandResponse, CommandServer, DaemonEvent,
    EventListener, EventNotifier, Feedback, Node, OpenError, Setpoint, Status, TopicPublisher,
    TopicSubscriber, JOINTS, PROTOCOL_VERSION,
};

/// Generous bound so that a broken test fails instead of hanging; never a timing claim.
const PATIENCE: Duration = Duration::from_secs(20);

fn instance(test: &str) -> String {
    format!("inchworm-test-{}-{test}", std::process::id())
}

fn setpoint(seq: u64) -> Setpoint {
    let mut q = [0.0; JOINTS];
    q[0] = seq as f64 * 0.01;
    Setpoint::new(
        seq,
        inchworm_protocol::monotonic_ns(),
        q,
        [0.0; JOINTS],
        [0.0; JOINTS],
        [true, false],
    )
}

#[test]
fn a_setpoint_round_trips_within_one_thread() {
    inchworm_protocol::set_log_level_quiet();
    let node = Node::open(&instance("setpoint_round_trip")).unwrap();
    let subscriber = TopicSubscriber::<Setpoint>::open(&node).unwrap();
    let publisher = TopicPublisher::<Setpoint>::open(&node).unwrap();

    assert_eq!(subscriber.try_recv().unwrap(), None);
    publisher.send(&setpoint(1)).unwrap();
    let received = subscriber
        .try_recv()
        .unwrap()
        .expect("the setpoint arrives");
    assert_eq!(received.seq, 1);
    assert_eq!(received, setpoint_with_stamp(1, received.sent_ns));
    assert_eq!(subscriber.try_recv().unwrap(), None);
}

fn setpoint_with_stamp(seq: u64, sent_ns: u64) -> Setpoint {
    Setpoint {
        sent_ns,
        ..setpoint(seq)
    }
}

#[test]
fn latest_drains_to_the_newest_sample() {
    let node = Node::open(&instance("latest_drains")).unwrap();
    let subscriber = TopicSubscriber::<Feedback>::open(&node).unwrap();
    let publisher = TopicPublisher::<Feedback>::open(&node).unwrap();
    let mut feedback = feedback();
    for seq in 1..=3 {
        feedback.seq = seq;
        publisher.send(&feedback).unwrap();
    }
    assert_eq!(subscriber.latest().unwrap().map(|f| f.seq), Some(3));
    assert_eq!(subscriber.latest().unwrap(), None);
}

#[test]
fn a_full_buffer_keeps_the_newest_samples() {
    let node = Node::open(&instance("full_buffer")).unwrap();
    let subscriber = TopicSubscriber::<Setpoint>::open(&node).unwrap();
    let publisher = TopicPublisher::<Setpoint>::open(&node).unwrap();
    for seq in 1..=100 {
        publisher.send(&setpoint(seq)).unwrap();
    }
    assert_eq!(subscriber.latest().unwrap().map(|s| s.seq), Some(100));
}

#[test]
fn wait_wakes_when_the_publisher_notifies() {
    let name = instance("wait_wakes");
    let (ready_tx, ready_rx) = mpsc::channel();
    let receiver_name = name.clone();
    let receiver = thread::spawn(move || {
        let node = Node::open(&receiver_name).unwrap();
        let subscriber = TopicSubscriber::<Setpoint>::open(&node).unwrap();
        assert!(subscriber.has_ready_event());
        ready_tx.send(()).unwrap();
        subscriber.wait(PATIENCE).unwrap()
    });

    let node = Node::open(&name).unwrap();
    let publisher = TopicPublisher::<Setpoint>::open(&node).unwrap();
    ready_rx.recv_timeout(PATIENCE).unwrap();
    publisher.send_and_notify(&setpoint(7)).unwrap();

    let woke_with = receiver.join().unwrap();
    assert_eq!(woke_with.map(|s| s.seq), Some(7));
}

#[test]
fn wait_returns_nothing_when_nothing_is_sent() {
    let node = Node::open(&instance("wait_times_out")).unwrap();
    let subscriber = TopicSubscriber::<Setpoint>::open(&node).unwrap();
    assert_eq!(subscriber.wait(Duration::from_millis(20)).unwrap(), None);
}

#[test]
fn a_status_subscriber_gets_the_newest_status_when_it_connects() {
    let node = Node::open(&instance("status_history")).unwrap();
    let publisher = TopicPublisher::<Status>::open(&node).unwrap();
    let mut status = status();
    status.tick = 41;
    publisher.send(&status).unwrap();
    status.tick = 42;
    publisher.send(&status).unwrap();

    let subscriber = TopicSubscriber::<Status>::open(&node).unwrap();
    // The daemon publishes continuously: its next send hands the history to the newcomer.
    status.tick = 43;
    publisher.send(&status).unwrap();
    let mut ticks = Vec::new();
    while let Some(s) = subscriber.try_recv().unwrap() {
        ticks.push(s.tick);
    }
    assert_eq!(ticks, vec![42, 43]);
}

#[test]
fn a_command_round_trips_to_the_server_and_back() {
    let name = instance("command_round_trip");
    let (ready_tx, ready_rx) = mpsc::channel();
    let server_name = name.clone();
    let server = thread::spawn(move || {
        let node = Node::open(&server_name).unwrap();
        let server = CommandServer::open(&node).unwrap();
        ready_tx.send(()).unwrap();
        let mut seen = Vec::new();
        let give_up = std::time::Instant::now() + PATIENCE;
        while seen.is_empty() && std::time::Instant::now() < give_up {
            server
                .serve_for(Duration::from_millis(100), |command| {
                    seen.push(*command);
                    CommandResponse::accepted(7)
                })
                .unwrap();
        }
        seen
    });

    ready_rx.recv_timeout(PATIENCE).unwrap();
    let node = Node::open(&name).unwrap();
    let client = CommandClient::open(&node).unwrap();
    let answer = client
        .call(&Command::step("base_2").unwrap(), PATIENCE)
        .unwrap();
    assert!(answer.is_accepted());
    assert_eq!(answer.goal_id, 7);

    let seen = server.join().unwrap();
    assert_eq!(seen.len(), 1);
    assert_eq!(seen[0].base_names()[0].as_str(), "base_2");
}

#[test]
fn a_rejection_carries_its_reason_back() {
    let name = instance("rejection_reason");
    let (ready_tx, ready_rx) = mpsc::channel();
    let server_name = name.clone();
    let serving = thread::spawn(move || {
        let node = Node::open(&server_name).unwrap();
        let server = CommandServer::open(&node).unwrap();
        ready_tx.send(()).unwrap();
        let give_up = std::time::Instant::now() + PATIENCE;
        while std::time::Instant::now() < give_up {
            if server
                .serve_for(Duration::from_millis(100), |_| {
                    CommandResponse::rejected(AbortCause::Busy, "busy")
                })
                .unwrap()
                > 0
            {
                return;
            }
        }
    });
    ready_rx.recv_timeout(PATIENCE).unwrap();
    let node = Node::open(&name).unwrap();
    let client = CommandClient::open(&node).unwrap();
    let answer = client.call(&Command::stop(), PATIENCE).unwrap();
    assert!(!answer.is_accepted());
    assert_eq!(answer.reason.as_str(), "busy");
    assert_eq!(
        answer.cause(),
        Ok(AbortCause::Busy),
        "the cause crosses the wire"
    );
    serving.join().unwrap();
}

#[test]
fn a_call_without_a_daemon_says_no_daemon_instead_of_waiting() {
    let name = instance("no_daemon");
    let node = Node::open(&name).unwrap();
    let client = CommandClient::open(&node).unwrap();
    // Were the call to wait for an answer, it would end in `Timeout` after PATIENCE.
    match client.call(&Command::stop(), PATIENCE) {
        Err(CallError::NoDaemon { instance }) => assert_eq!(instance, name),
        other => panic!("expected NoDaemon, got {other:?}"),
    }
    let message = CallError::NoDaemon {
        instance: name.clone(),
    }
    .to_string();
    assert!(message.contains("no daemon is running"), "{message}");
    assert!(message.contains(&name), "{message}");
}

#[test]
fn a_second_daemon_on_one_instance_is_refused() {
    let node = Node::open(&instance("second_daemon")).unwrap();
    let _first = CommandServer::open(&node).unwrap();
    match CommandServer::open(&node) {
        Err(OpenError::Service { reason, .. }) => {
            assert!(reason.contains("already serves"), "{reason}")
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn two_instances_do_not_see_each_other() {
    let node_a = Node::open(&instance("isolation_a")).unwrap();
    let node_b = Node::open(&instance("isolation_b")).unwrap();
    let subscriber_a = TopicSubscriber::<Setpoint>::open(&node_a).unwrap();
    let subscriber_b = TopicSubscriber::<Setpoint>::open(&node_b).unwrap();
    let publisher_a = TopicPublisher::<Setpoint>::open(&node_a).unwrap();
    let _server_a = CommandServer::open(&node_a).unwrap();
    let listener_b = EventListener::open(&node_b).unwrap();
    let notifier_a = EventNotifier::open(&node_a).unwrap();

    publisher_a.send_and_notify(&setpoint(1)).unwrap();
    notifier_a.notify(DaemonEvent::Fault).unwrap();

    assert_eq!(subscriber_a.try_recv().unwrap().map(|s| s.seq), Some(1));
    assert_eq!(subscriber_b.try_recv().unwrap(), None);
    assert_eq!(listener_b.try_wait().unwrap(), None);
    let client_b = CommandClient::open(&node_b).unwrap();
    assert!(matches!(
        client_b.call(&Command::stop(), PATIENCE),
        Err(CallError::NoDaemon { .. })
    ));
}

#[test]
fn a_peer_of_another_protocol_version_is_refused_at_connect() {
    let name = instance("version_mismatch");
    let ours = Node::open(&name).unwrap();
    let _subscriber = TopicSubscriber::<Setpoint>::open(&ours).unwrap();
    let _server = CommandServer::open(&ours).unwrap();
    let _listener = EventListener::open(&ours).unwrap();

    let newer = Node::open_as_protocol_version(&name, PROTOCOL_VERSION + 1).unwrap();
    let theirs = PROTOCOL_VERSION.to_string();
    let expect_mismatch = |result: Result<(), OpenError>| match result {
        Err(error @ OpenError::VersionMismatch { .. }) => {
            let OpenError::VersionMismatch {
                ours,
                theirs: found,
                ..
            } = &error
            else {
                unreachable!()
            };
            assert_eq!(*ours, PROTOCOL_VERSION + 1);
            assert_eq!(found, &theirs);
            let message = error.to_string();
            assert!(message.contains("protocol version"), "{message}");
        }
        other => panic!("expected a version mismatch, got {other:?}"),
    };
    expect_mismatch(TopicPublisher::<Setpoint>::open(&newer).map(|_| ()));
    expect_mismatch(CommandClient::open(&newer).map(|_| ()));
    expect_mismatch(EventNotifier::open(&newer).map(|_| ()));
}

#[test]
fn every_event_signalled_is_heard_once() {
    let node = Node::open(&instance("events")).unwrap();
    let listener = EventListener::open(&node).unwrap();
    let notifier = EventNotifier::open(&node).unwrap();

    notifier.notify(DaemonEvent::Latched).unwrap();
    notifier.notify(DaemonEvent::GoalFinished).unwrap();
    notifier.notify(DaemonEvent::Latched).unwrap();

    let mut heard = Vec::new();
    while let Some(event) = listener.try_wait().unwrap() {
        heard.push(event);
    }
    heard.sort_by_key(|e| e.id());
    assert_eq!(
        heard,
        vec![
            DaemonEvent::GoalFinished,
            DaemonEvent::Latched,
            DaemonEvent::Latched
        ]
    );
    assert_eq!(
        listener.timed_wait(Duration::from_millis(10)).unwrap(),
        None
    );
}

#[test]
fn timed_wait_wakes_on_an_event_from_another_thread() {
    let name = instance("event_wakes");
    let (ready_tx, ready_rx) = mpsc::channel();
    let listener_name = name.clone();
    let listening = thread::spawn(move || {
        let node = Node::open(&listener_name).unwrap();
        let listener = EventListener::open(&node).unwrap();
        ready_tx.send(()).unwrap();
        listener.timed_wait(PATIENCE).unwrap()
    });
    let node = Node::open(&name).unwrap();
    let notifier = EventNotifier::open(&node).unwrap();
    ready_rx.recv_timeout(PATIENCE).unwrap();
    notifier.notify(DaemonEvent::Unlatched).unwrap();
    assert_eq!(listening.join().unwrap(), Some(DaemonEvent::Unlatched));
}

#[test]
fn an_instance_name_too_long_for_iceoryx2_is_refused_with_the_name() {
    let long = "x".repeat(400);
    match Node::open(&long) {
        Err(error @ OpenError::InvalidName { .. }) => {
            assert!(error.to_string().contains(&long), "{error}")
        }
        other => panic!("expected an invalid name, got {other:?}"),
    }
}

fn feedback() -> Feedback {
    // Every other field as empty() has it: zero clocks, joints at zero.
    Feedback {
        magnet_on: [1, 0],
        latched: [1, 0],
        latched_base: [0, -1],
        ..Feedback::empty()
    }
}

fn status() -> Status {
    Status {
        latched: [1, 0],
        latched_base: [0, -1],
        ..Status::empty()
    }
}
