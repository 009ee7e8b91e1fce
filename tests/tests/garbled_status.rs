//! A daemon whose status carries a code this armctl does not know (a phase, an
//! outcome or a fault byte outside its enum): the real armctl refuses the status,
//! naming the instance, the field and the byte, instead of showing it as some
//! other phase. The "daemon" is the test itself: a command server (so that
//! armctl finds a daemon) and a status publisher over real iceoryx2.
use inchworm_protocol::{CommandServer, Node, Status, TopicPublisher};
use inchworm_tests::{armctl, run, text, unique_instance};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Publishes `status` every 10 ms on `instance` until `stop` is set.
fn fake_daemon(instance: String, status: Status, stop: Arc<AtomicBool>) {
    inchworm_protocol::set_log_level_quiet();
    let node = Node::open(&instance).expect("node");
    let _commands = CommandServer::open(&node).expect("command server");
    let publisher = TopicPublisher::<Status>::open(&node).expect("status publisher");
    while !stop.load(Ordering::SeqCst) {
        publisher.send(&status).expect("send status");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn armctl_refuses_a_status_with_an_unknown_code_naming_it() {
    for (field, garble, expected) in [
        (
            "phase",
            Status {
                phase: 42,
                ..Status::empty()
            },
            "phase code 42 is unknown",
        ),
        (
            "outcome",
            Status {
                last_outcome: 9,
                ..Status::empty()
            },
            "outcome code 9 is unknown",
        ),
        (
            "fault",
            Status {
                fault_code: 77,
                ..Status::empty()
            },
            "daemon fault code 77 is unknown",
        ),
    ] {
        let instance = unique_instance(&format!("garbled-{field}"));
        let stop = Arc::new(AtomicBool::new(false));
        let daemon = {
            let (instance, stop) = (instance.clone(), stop.clone());
            std::thread::spawn(move || fake_daemon(instance, garble, stop))
        };
        std::thread::sleep(Duration::from_millis(300));
        for args in [vec!["status"], vec!["status", "--json"]] {
            let mut all = args.clone();
            all.extend(["--instance", instance.as_str()]);
            let out = run(armctl(), &all, Duration::from_secs(30));
            let stderr = text(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(1),
                "{args:?} took a garbled {field}"
            );
            assert!(
                stderr.contains(&format!(
                    "the daemon on instance `{instance}` published a status this armctl cannot read: status: {expected}"
                )),
                "{args:?}: {stderr}"
            );
            assert!(text(&out.stdout).is_empty(), "{args:?} printed a status");
        }
        stop.store(true, Ordering::SeqCst);
        daemon.join().expect("the fake daemon");
    }
}
