//! The armsim loop over real iceoryx2, hosted in a thread as `armctl demo`
//! does, each test under an instance name of its own.
use inchworm_backend::{run, RunConfig, WaitMode};
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::{
    monotonic_ns, Feedback, Node, Setpoint, SetpointVerdict, TopicPublisher, TopicSubscriber,
    JOINTS,
};
use inchworm_sim::SIMULATORS;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn unique_instance(tag: &str) -> String {
    format!(
        "armsim-test-{tag}-{}-{}",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    )
}

fn config(instance: &str, wait: WaitMode) -> RunConfig {
    RunConfig {
        instance: instance.to_string(),
        arm: ArmModel::preset("default").expect("default arm"),
        world: World::preset("default").expect("default world"),
        wait,
    }
}

fn next_feedback(
    feedback: &TopicSubscriber<Feedback>,
    wanted: impl Fn(&Feedback) -> bool,
) -> Feedback {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Some(fb) = feedback
            .wait(Duration::from_millis(50))
            .expect("feedback wait works")
        {
            if wanted(&fb) {
                return fb;
            }
        }
    }
    panic!("no matching feedback within 10 s");
}

fn answers_setpoints_and_reports_idle_state(wait: WaitMode) {
    let instance = unique_instance(wait.name());
    let shutdown = Arc::new(AtomicBool::new(false));
    let sim = {
        let config = config(&instance, wait);
        let shutdown = shutdown.clone();
        let backend = SIMULATORS
            .make("kinematic")
            .expect("kinematic is registered");
        std::thread::spawn(move || run(config, backend, &shutdown))
    };
    let node = Node::open(&instance).expect("node");
    let feedback = TopicSubscriber::<Feedback>::open(&node).expect("feedback subscriber");
    let setpoints = TopicPublisher::<Setpoint>::open(&node).expect("setpoint publisher");

    let idle = next_feedback(&feedback, |fb| fb.seq == 0);
    assert_eq!(
        idle.setpoint_sent_ns, 0,
        "idle feedback answers no setpoint"
    );
    assert!(idle.is_latched(0), "end 0 starts latched");
    assert_eq!(idle.latched_base, [0, -1]);
    assert_eq!(idle.magnet_on, [1, 0]);

    let world = World::preset("default").expect("default world");
    let sent_ns = monotonic_ns();
    let good = Setpoint::new(
        1,
        sent_ns,
        world.home,
        [0.0; JOINTS],
        [0.0; JOINTS],
        [true, false],
    );
    setpoints.send_and_notify(&good).expect("send setpoint");
    let answer = next_feedback(&feedback, |fb| fb.seq == 1);
    assert_eq!(
        answer.setpoint_sent_ns, sent_ns,
        "the setpoint's send time is echoed"
    );
    assert!(
        answer.received_ns >= sent_ns && answer.sent_ns >= answer.received_ns,
        "timestamps are in order"
    );
    assert_eq!(answer.verdict(), Ok(SetpointVerdict::Applied));
    assert_eq!(answer.q, world.home);
    assert_eq!(
        answer.effort, [0.0; JOINTS],
        "the kinematic model has no forces"
    );
    assert_eq!(answer.fault(), Ok(inchworm_protocol::FaultCode::None));

    let mut bad = Setpoint::new(
        2,
        monotonic_ns(),
        world.home,
        [0.0; JOINTS],
        [0.0; JOINTS],
        [false, false],
    );
    bad.q[1] = f64::NAN;
    setpoints.send_and_notify(&bad).expect("send setpoint");
    let refused = next_feedback(&feedback, |fb| fb.seq == 2);
    assert_eq!(refused.verdict(), Ok(SetpointVerdict::RejectedNotFinite));
    assert!(
        refused.is_latched(0),
        "a refused setpoint's magnet command is ignored"
    );

    let mut malformed = Setpoint::new(
        3,
        monotonic_ns(),
        world.home,
        [0.0; JOINTS],
        [0.0; JOINTS],
        [true, false],
    );
    malformed.magnet_on[1] = 7;
    setpoints
        .send_and_notify(&malformed)
        .expect("send setpoint");
    let refused = next_feedback(&feedback, |fb| fb.seq == 3);
    assert_eq!(refused.verdict(), Ok(SetpointVerdict::RejectedMalformed));
    assert_eq!(
        refused.magnet_on[1], 0,
        "a magnet byte of 7 does not turn it on"
    );

    shutdown.store(true, Ordering::SeqCst);
    let report = sim
        .join()
        .expect("sim thread does not panic")
        .expect("sim loop ends cleanly");
    assert_eq!(report.setpoints_received, 3);
    assert_eq!(report.setpoints_applied, 1);
    assert_eq!(report.setpoints_rejected, 2);
    assert_eq!(report.feedback_published, 3);
    assert!(report.idle_feedback_published >= 1);
}

#[test]
fn the_loop_answers_setpoints_and_reports_idle_state_waiting_on_events() {
    answers_setpoints_and_reports_idle_state(WaitMode::Event);
}

#[test]
fn the_loop_answers_setpoints_and_reports_idle_state_busy_polling() {
    answers_setpoints_and_reports_idle_state(WaitMode::Poll);
}
