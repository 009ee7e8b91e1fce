//! The armsim process loop: setpoints in over iceoryx2, one backend step per
//! setpoint, feedback out.
//!
//! Feedback semantics:
//! - For every setpoint received: stamp `received_ns`, `Backend::write`,
//!   `Backend::read` at the same instant, publish a [`Feedback`] that echoes
//!   the setpoint's `seq` and `sent_ns` (as `setpoint_sent_ns`), carries the
//!   verdict, the measured joints, magnets, latches and latch-failed flags,
//!   and `sent_ns` stamped just before sending; then notify the feedback
//!   event.
//! - When no setpoint has arrived for [`IDLE_FEEDBACK_PERIOD`] (and once right
//!   after start), an *idle* feedback is published: `seq` 0 and
//!   `setpoint_sent_ns` 0 mean "answers no setpoint", the verdict is
//!   `Applied` (nothing was refused), `received_ns` is the time of the read.
//!   This is how a daemon sees the initial state before it sends anything.
//!   Daemons number setpoints from 1.
//!
//! Wait modes: [`WaitMode::Event`] sleeps on the setpoint ready event (with a
//! timeout so that shutdown and idle feedback are never late);
//! [`WaitMode::Poll`] spins on the subscriber, which costs a whole core.
use crate::backend::{Backend, BackendSetup, MeasuredState};
use crate::error::SimError;
use crate::kinematic::KinematicBackend;
use inchworm_kinematics::{arm_fingerprint, setup_fingerprint, world_fingerprint, ArmModel, World};
use inchworm_protocol::{
    monotonic_ns, new_incarnation_id, FaultCode, Feedback, InstanceOwner, Node, Reason, Role,
    Setpoint, SetpointVerdict, TopicPublisher, TopicSubscriber, JOINTS, PROTOCOL_VERSION,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Idle feedback period: feedback is published at least this often.
pub const IDLE_FEEDBACK_PERIOD: Duration = Duration::from_millis(100);

/// Longest single wait for a setpoint in [`WaitMode::Event`], so that the
/// shutdown flag is seen promptly.
pub const SHUTDOWN_POLL_PERIOD: Duration = Duration::from_millis(20);

/// How the loop waits for setpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum WaitMode {
    /// Sleep on the setpoint ready event (with a timeout).
    #[default]
    Event,
    /// Busy-poll the setpoint subscriber (one core at 100%).
    Poll,
}

impl WaitMode {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            WaitMode::Event => "event",
            WaitMode::Poll => "poll",
        }
    }
}

/// Which backend the loop drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendKind {
    /// Ideal joints at their velocity limits, forward kinematics, magnets with a capture envelope.
    #[default]
    Kinematic,
}

impl BackendKind {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Kinematic => "kinematic",
        }
    }
}

/// Everything [`run`] needs.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Service prefix (`--instance`).
    pub instance: String,
    /// The arm model.
    pub arm: ArmModel,
    /// The world of bases; the arm starts as the world says.
    pub world: World,
    /// How to wait for setpoints.
    pub wait: WaitMode,
    /// Which backend to run.
    pub backend: BackendKind,
}

impl SimConfig {
    /// One line describing this configuration, for a startup message.
    pub fn describe(&self) -> String {
        format!(
            "armsim: instance `{}`, backend {}, wait {}, arm `{}`, world `{}` ({} bases)",
            self.instance,
            self.backend.name(),
            self.wait.name(),
            self.arm.name,
            self.world.name,
            self.world.bases.len()
        )
    }
}

/// What the loop did, returned on a clean shutdown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimReport {
    /// Setpoints taken from the subscriber.
    pub setpoints_received: u64,
    /// Of those, applied by the backend.
    pub setpoints_applied: u64,
    /// Of those, refused (the arm held).
    pub setpoints_rejected: u64,
    /// Feedback samples answering a setpoint.
    pub feedback_published: u64,
    /// Idle feedback samples (`seq` 0).
    pub idle_feedback_published: u64,
    /// Feedback samples that could not be published (the loop goes on).
    pub feedback_failures: u64,
}

/// Run the armsim loop until `shutdown` is set; then deactivate the backend
/// and return what was done. Opens its iceoryx2 node and ports on the
/// calling thread, so it can run on a thread of its own in another program.
pub fn run(config: SimConfig, shutdown: &AtomicBool) -> Result<SimReport, SimError> {
    match config.backend {
        BackendKind::Kinematic => run_backend(config, KinematicBackend::new(), shutdown),
    }
}

fn run_backend<B: Backend>(
    config: SimConfig,
    mut backend: B,
    shutdown: &AtomicBool,
) -> Result<SimReport, SimError> {
    let SimConfig {
        instance,
        arm,
        world,
        wait,
        ..
    } = config;
    let open_error = |what: &'static str, reason: String| SimError::Open {
        what,
        instance: instance.clone(),
        reason,
    };
    // One backend per instance: refused here, before any port is opened.
    let _owner = InstanceOwner::claim(&instance, Role::Backend)
        .map_err(|e| open_error("the backend role", e.to_string()))?;
    let stamp = Stamp {
        incarnation: new_incarnation_id(),
        setup: setup_fingerprint(&arm, &world),
        arm: arm_fingerprint(&arm),
        world: world_fingerprint(&world),
    };
    let node = Node::open_named(&instance, "armsim")
        .map_err(|e| open_error("iceoryx2 node", e.to_string()))?;
    let setpoints = TopicSubscriber::<Setpoint>::open(&node)
        .map_err(|e| open_error("setpoint subscriber", e.to_string()))?;
    let feedback = TopicPublisher::<Feedback>::open(&node)
        .map_err(|e| open_error("feedback publisher", e.to_string()))?;

    let backend_error = |name: &'static str| {
        move |source| SimError::Backend {
            backend: name,
            source,
        }
    };
    let name = backend.name();
    backend
        .configure(BackendSetup::at_world_start(arm, world))
        .map_err(backend_error(name))?;
    backend
        .activate(monotonic_ns())
        .map_err(backend_error(name))?;

    let mut report = SimReport::default();
    let idle_period_ns = IDLE_FEEDBACK_PERIOD.as_nanos() as u64;
    let mut last_feedback_ns = 0u64;
    let publish = |fb: &mut Feedback, report: &mut SimReport| {
        stamp.apply(fb);
        fb.sent_ns = monotonic_ns();
        let ok = feedback.send_and_notify(fb).is_ok();
        if !ok {
            report.feedback_failures += 1;
        }
        ok
    };

    while !shutdown.load(Ordering::Relaxed) {
        let now = monotonic_ns();
        if now.saturating_sub(last_feedback_ns) >= idle_period_ns {
            let state = backend.read(now).map_err(backend_error(name))?;
            let mut fb = feedback_from(&state, 0, 0, now, SetpointVerdict::Applied);
            if publish(&mut fb, &mut report) {
                report.idle_feedback_published += 1;
            }
            last_feedback_ns = now;
        }
        let received = match wait {
            WaitMode::Event => {
                let until_idle =
                    idle_period_ns.saturating_sub(monotonic_ns().saturating_sub(last_feedback_ns));
                let timeout = Duration::from_nanos(until_idle).min(SHUTDOWN_POLL_PERIOD);
                setpoints.wait(timeout).map_err(|e| SimError::Receive {
                    instance: instance.clone(),
                    reason: e.to_string(),
                })?
            }
            WaitMode::Poll => {
                let sample = setpoints.try_recv().map_err(|e| SimError::Receive {
                    instance: instance.clone(),
                    reason: e.to_string(),
                })?;
                if sample.is_none() {
                    std::hint::spin_loop();
                }
                sample
            }
        };
        let Some(setpoint) = received else {
            continue;
        };
        let received_ns = monotonic_ns();
        report.setpoints_received += 1;
        let verdict = backend
            .write(&setpoint, received_ns)
            .map_err(backend_error(name))?;
        if verdict == SetpointVerdict::Applied {
            report.setpoints_applied += 1;
        } else {
            report.setpoints_rejected += 1;
        }
        let state = backend.read(received_ns).map_err(backend_error(name))?;
        let mut fb = feedback_from(&state, setpoint.seq, setpoint.sent_ns, received_ns, verdict);
        if publish(&mut fb, &mut report) {
            report.feedback_published += 1;
        }
        last_feedback_ns = received_ns;
    }
    backend.deactivate().map_err(backend_error(name))?;
    Ok(report)
}

/// Who sent a feedback: this run's incarnation and the fingerprints of its arm and world.
struct Stamp {
    incarnation: u64,
    setup: u64,
    arm: u64,
    world: u64,
}

impl Stamp {
    fn apply(&self, fb: &mut Feedback) {
        fb.backend_incarnation = self.incarnation;
        fb.setup_fingerprint = self.setup;
        fb.arm_fingerprint = self.arm;
        fb.world_fingerprint = self.world;
    }
}

/// The wire form of a measured state answering setpoint `seq` (0: none).
/// `sent_ns` is left 0 for the publisher to stamp.
pub fn feedback_from(
    state: &MeasuredState,
    seq: u64,
    setpoint_sent_ns: u64,
    received_ns: u64,
    verdict: SetpointVerdict,
) -> Feedback {
    let mut q = [0.0; JOINTS];
    let mut qd = [0.0; JOINTS];
    q.copy_from_slice(state.q.as_slice());
    qd.copy_from_slice(state.qd.as_slice());
    let flag = |b: bool| b as u8;
    let [end0, end1] = state.ends;
    let base = |b: Option<usize>| b.map_or(-1, |i| i as i32);
    Feedback {
        version: PROTOCOL_VERSION,
        magnet_on: [flag(end0.magnet_on), flag(end1.magnet_on)],
        latched: [flag(end0.is_latched()), flag(end1.is_latched())],
        latched_base: [base(end0.latched_base), base(end1.latched_base)],
        verdict: verdict as u8,
        latch_failed: [flag(end0.latch_failed), flag(end1.latch_failed)],
        fault_code: FaultCode::None as u8,
        _pad: [0; 4],
        seq,
        setpoint_sent_ns,
        received_ns,
        sent_ns: 0,
        backend_incarnation: 0,
        setup_fingerprint: 0,
        arm_fingerprint: 0,
        world_fingerprint: 0,
        q,
        qd,
        effort: [0.0; JOINTS],
        fault_detail: Reason::empty(),
    }
}
