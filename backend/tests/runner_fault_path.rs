//! The runner's non-fatal fault path over real iceoryx2: a backend that
//! reports a fault has it carried in the feedback (code and detail) and goes
//! on answering setpoints; the runner stamps its incarnation, the setup
//! fingerprint and the efforts.
use inchworm_backend::{
    run, Backend, BackendCommand, BackendError, BackendFault, BackendSetup, ConfiguredBackend,
    EndState, JointCommand, MeasuredState, RunConfig, WaitMode,
};
use inchworm_kinematics::{setup_fingerprint, ArmModel, JointVector, World};
use inchworm_protocol::{
    monotonic_ns, FaultCode, Feedback, Node, Setpoint, TopicPublisher, TopicSubscriber, JOINTS,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A test double: joints jump to the reference, the effort is the reference
/// velocity, and a reference for joint 1 above [`FAULT_ABOVE`] makes it report
/// a drive fault (and hold) instead of moving.
struct FaultOnFarReference;

/// [`FaultOnFarReference`] configured: the state it reports.
struct FaultOnFarReferenceArm {
    state: MeasuredState,
}

const FAULT_ABOVE: f64 = 0.5;

const NAME: &str = "fault-on-far-reference";

impl Backend for FaultOnFarReference {
    type Configured = FaultOnFarReferenceArm;
    fn name(&self) -> &'static str {
        NAME
    }
    fn configure(self, setup: &BackendSetup) -> Result<FaultOnFarReferenceArm, BackendError> {
        let mut ends = [EndState::default(); 2];
        ends[setup.initial.support.index()] = EndState {
            magnet_on: true,
            latched_base: Some(setup.initial.support_base),
            latch_failed: false,
            coil_current_ma: 0,
        };
        Ok(FaultOnFarReferenceArm {
            state: MeasuredState {
                time_ns: 0,
                q: setup.initial.q,
                qd: JointVector::zeros(),
                effort: JointVector::zeros(),
                ends,
                fault: None,
                brakes_engaged: false,
                estop_input: false,
            },
        })
    }
}

impl ConfiguredBackend for FaultOnFarReferenceArm {
    fn name(&self) -> &'static str {
        NAME
    }
    fn advance_to(&mut self, now_ns: u64) {
        self.state.time_ns = now_ns;
    }
    fn read(&self) -> MeasuredState {
        self.state
    }
    fn write(&mut self, command: &BackendCommand) {
        let state = &mut self.state;
        let JointCommand { q, qd, .. } = command.joints;
        if q[0] > FAULT_ABOVE {
            state.fault = Some(BackendFault::formatted(
                FaultCode::DriveFault,
                format_args!(
                    "joint 1 reference {:.2} rad is past {FAULT_ABOVE} rad",
                    q[0]
                ),
            ));
            return;
        }
        state.q = q;
        state.effort = qd;
        state.fault = None;
    }
    fn hold(&mut self) {}
}

fn next_feedback(feedback: &TopicSubscriber<Feedback>, seq: u64) -> Feedback {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Some(fb) = feedback
            .wait(Duration::from_millis(50))
            .expect("wait works")
        {
            if fb.seq == seq {
                return fb;
            }
        }
    }
    panic!("no feedback for setpoint {seq} within 10 s");
}

#[test]
fn a_fault_travels_in_the_feedback_and_the_backend_keeps_answering() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!(
        "runner-fault-{}-{}",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    );
    let arm = ArmModel::preset("default").expect("default arm");
    let world = World::preset("default").expect("default world");
    let config = RunConfig {
        instance: instance.clone(),
        arm: arm.clone(),
        world: world.clone(),
        wait: WaitMode::Event,
    };
    let shutdown = Arc::new(AtomicBool::new(false));
    let runner = {
        let shutdown = shutdown.clone();
        std::thread::spawn(move || run(config, FaultOnFarReference, &shutdown))
    };
    let node = Node::open(&instance).expect("node");
    let feedback = TopicSubscriber::<Feedback>::open(&node).expect("feedback subscriber");
    let setpoints = TopicPublisher::<Setpoint>::open(&node).expect("setpoint publisher");
    let send = |seq: u64, q0: f64| {
        let mut q = world.home;
        q[0] = q0;
        let sp = Setpoint::new(
            seq,
            monotonic_ns(),
            q,
            [0.25; JOINTS],
            [0.0; JOINTS],
            [true, false],
        );
        setpoints.send_and_notify(&sp).expect("send");
        next_feedback(&feedback, seq)
    };

    // The runner is up and its ports are connected once its idle feedback (seq 0)
    // arrives: a setpoint sent before that may find no subscriber (a loaded machine
    // starts the runner's thread late).
    next_feedback(&feedback, 0);
    let healthy = send(1, 0.1);
    assert_eq!(healthy.fault(), Ok(FaultCode::None));
    assert!(healthy.fault_detail.is_empty());
    assert_eq!(healthy.effort, [0.25; JOINTS], "efforts are carried");
    assert_ne!(
        healthy.backend_incarnation, 0,
        "the runner states its incarnation"
    );
    assert_eq!(healthy.setup_fingerprint, setup_fingerprint(&arm, &world));

    let faulted = send(2, 0.9);
    assert_eq!(faulted.fault(), Ok(FaultCode::DriveFault));
    assert_eq!(
        faulted.fault_detail.as_str(),
        "joint 1 reference 0.90 rad is past 0.5 rad"
    );
    assert_eq!(faulted.q[0], 0.1, "the faulted backend held");

    let recovered = send(3, 0.2);
    assert_eq!(
        recovered.fault(),
        Ok(FaultCode::None),
        "the backend kept running"
    );
    assert_eq!(recovered.q[0], 0.2);
    assert_eq!(recovered.backend_incarnation, healthy.backend_incarnation);

    shutdown.store(true, Ordering::SeqCst);
    let report = runner
        .join()
        .expect("runner does not panic")
        .expect("runner ends cleanly");
    assert_eq!(report.setpoints_applied, 3);
    assert_eq!(report.faulted_feedback, 1);
}

#[test]
fn a_second_backend_on_one_instance_is_refused() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!(
        "runner-owner-{}-{}",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    );
    let config = RunConfig {
        instance: instance.clone(),
        arm: ArmModel::preset("default").expect("default arm"),
        world: World::preset("default").expect("default world"),
        wait: WaitMode::Event,
    };
    let shutdown = Arc::new(AtomicBool::new(false));
    let first = {
        let shutdown = shutdown.clone();
        let config = config.clone();
        std::thread::spawn(move || run(config, FaultOnFarReference, &shutdown))
    };
    // The first runner answers once it holds the claim.
    let node = Node::open(&instance).expect("node");
    let feedback = TopicSubscriber::<Feedback>::open(&node).expect("feedback subscriber");
    next_feedback(&feedback, 0);
    let second = run(config, FaultOnFarReference, &AtomicBool::new(true));
    let error = second.expect_err("a second backend is refused").to_string();
    assert!(
        error.contains(&instance) && error.contains("backend"),
        "the refusal names the instance and the role: {error}"
    );
    shutdown.store(true, Ordering::SeqCst);
    first
        .join()
        .expect("no panic")
        .expect("first runner ends cleanly");
}
