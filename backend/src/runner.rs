//! The runner: any [`Backend`] served over iceoryx2, setpoints in, feedback
//! out. armsim runs it; so can a thread of another program.
//!
//! At start it claims the instance's backend role ([`InstanceOwner`]: a
//! second backend on one instance is refused), draws its incarnation id and
//! computes the setup fingerprint of its arm and world; both go into every
//! feedback.
//!
//! Feedback semantics:
//! - For every setpoint received: stamp `received_ns`, [`Driver::apply`]
//!   (advance to that instant, validate and decode once, write or hold),
//!   read, and publish a [`Feedback`] that echoes the setpoint's `seq` and
//!   `sent_ns` (as `setpoint_sent_ns`), carries the verdict, the measured
//!   joints, efforts, magnets, latches, latch-failed flags and any standing
//!   fault, the backend's drives (none for a simulator), the runner's
//!   incarnation and setup fingerprint, and `sent_ns`
//!   stamped just before sending; then notify the feedback event.
//! - When no setpoint has arrived for [`IDLE_FEEDBACK_PERIOD`] (and once right
//!   after start), an *idle* feedback is published: `seq` 0 and
//!   `setpoint_sent_ns` 0 mean "answers no setpoint", the verdict is
//!   `Applied` (nothing was refused), `received_ns` is the time of the read.
//!   This is how a daemon sees the initial state before it sends anything.
//!   Daemons number setpoints from 1.
//! - A backend fault is not an error: it travels in the feedback and the
//!   loop goes on. Only a setup or start the backend refuses, time that
//!   went backwards and iceoryx2 failures end the run.
//!
//! Wait modes: [`WaitMode::Event`] sleeps on the setpoint ready event (with a
//! timeout so that shutdown and idle feedback are never late);
//! [`WaitMode::Poll`] spins on the subscriber, which costs a whole core.
use crate::backend::{Backend, ConfiguredBackend};
use crate::driver::{ActiveDriver, Driver};
use crate::error::{RunError, TimeWentBackwards};
use crate::feedback::{drive_reports, feedback_from, BackendIdentity};
use crate::setup::BackendSetup;
use inchworm_kinematics::{arm_fingerprint, setup_fingerprint, world_fingerprint, ArmModel, World};
use inchworm_protocol::{
    monotonic_ns, new_incarnation_id, Feedback, InstanceOwner, Node, Role, Setpoint,
    SetpointVerdict, TopicPublisher, TopicSubscriber,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Idle feedback period: feedback is published at least this often.
pub const IDLE_FEEDBACK_PERIOD: Duration = Duration::from_millis(100);

/// [`IDLE_FEEDBACK_PERIOD`] in nanoseconds.
const IDLE_PERIOD_NS: u64 = IDLE_FEEDBACK_PERIOD.as_nanos() as u64;

/// Longest single wait for a setpoint in [`WaitMode::Event`], so that the
/// shutdown flag is seen promptly.
pub const SHUTDOWN_POLL_PERIOD: Duration = Duration::from_millis(20);

/// How the loop waits for setpoints (defined with the ports, where the flag finds it too).
pub use inchworm_protocol::WaitMode;

/// Everything [`run`] needs besides the backend.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Service prefix (`--instance`).
    pub instance: String,
    /// The arm model.
    pub arm: ArmModel,
    /// The world of bases; the arm starts as the world says.
    pub world: World,
    /// How to wait for setpoints.
    pub wait: WaitMode,
}

impl RunConfig {
    /// One line describing this configuration with `backend`, for a startup message.
    pub fn describe(&self, backend: &str) -> String {
        format!(
            "armsim: instance `{}`, backend {backend}, wait {}, arm `{}`, world `{}` ({} bases)",
            self.instance,
            self.wait.name(),
            self.arm.name,
            self.world.name,
            self.world.bases.len()
        )
    }
}

/// What the loop did, returned on a clean shutdown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunReport {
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
    /// Feedback samples that carried a fault.
    pub faulted_feedback: u64,
}

/// Serve `backend` until `shutdown` is set; then deactivate it and return
/// what was done. Opens its iceoryx2 node and ports on the calling thread,
/// so it can run on a thread of its own in another program.
pub fn run<B: Backend>(
    config: RunConfig,
    backend: B,
    shutdown: &AtomicBool,
) -> Result<RunReport, RunError> {
    let RunConfig {
        instance,
        arm,
        world,
        wait,
    } = config;
    // One backend per instance: held until this function returns.
    let _owner = InstanceOwner::claim(&instance, Role::Backend)
        .map_err(|source| RunError::InstanceTaken { source })?;
    let ports = Ports::open(&instance)?;
    let identity = BackendIdentity {
        incarnation: new_incarnation_id(),
        setup_fingerprint: setup_fingerprint(&arm, &world),
        arm_fingerprint: arm_fingerprint(&arm),
        world_fingerprint: world_fingerprint(&world),
    };
    let mut driver = Driver::new(backend);
    driver.set_incarnation(identity.incarnation);
    let name = driver.name();
    let driver = driver
        .start(BackendSetup::at_world_start(arm, world), monotonic_ns())
        .map_err(|source| RunError::Backend {
            backend: name,
            source,
        })?;
    let mut serving = Serving {
        instance: &instance,
        ports,
        driver,
        identity,
        report: RunReport::default(),
        last_feedback_ns: 0,
    };
    while !shutdown.load(Ordering::Relaxed) {
        serving.idle_feedback_if_due()?;
        if let Some(setpoint) = serving.receive(wait)? {
            serving.answer(&setpoint)?;
        }
    }
    serving.driver.deactivate();
    Ok(serving.report)
}

/// The runner's iceoryx2 node and ports: setpoints in, feedback out.
struct Ports {
    _node: Node,
    setpoints: TopicSubscriber<Setpoint>,
    feedback: TopicPublisher<Feedback>,
}

impl Ports {
    fn open(instance: &str) -> Result<Ports, RunError> {
        let open_error = |what: &'static str, reason: String| RunError::Open {
            what,
            instance: instance.to_string(),
            reason,
        };
        let node = Node::open_named(instance, "armsim")
            .map_err(|e| open_error("iceoryx2 node", e.to_string()))?;
        let setpoints = TopicSubscriber::<Setpoint>::open(&node)
            .map_err(|e| open_error("setpoint subscriber", e.to_string()))?;
        let feedback = TopicPublisher::<Feedback>::open(&node)
            .map_err(|e| open_error("feedback publisher", e.to_string()))?;
        Ok(Ports {
            _node: node,
            setpoints,
            feedback,
        })
    }
}

/// An active backend being served: its ports, its identity in every feedback, and
/// what was done so far.
struct Serving<'a, C: ConfiguredBackend> {
    instance: &'a str,
    ports: Ports,
    driver: ActiveDriver<C>,
    identity: BackendIdentity,
    report: RunReport,
    last_feedback_ns: u64,
}

impl<C: ConfiguredBackend> Serving<'_, C> {
    fn time_error(&self, source: TimeWentBackwards) -> RunError {
        RunError::Time {
            backend: self.driver.name(),
            source,
        }
    }

    /// An idle feedback (`seq` 0) when none went out for [`IDLE_FEEDBACK_PERIOD`].
    fn idle_feedback_if_due(&mut self) -> Result<(), RunError> {
        let now = monotonic_ns();
        if now.saturating_sub(self.last_feedback_ns) < IDLE_PERIOD_NS {
            return Ok(());
        }
        self.driver
            .advance_to(now)
            .map_err(|e| self.time_error(e))?;
        let state = self.driver.read();
        let mut fb = feedback_from(&state, self.identity, 0, 0, now, SetpointVerdict::Applied);
        if self.publish(&mut fb) {
            self.report.idle_feedback_published += 1;
        }
        self.last_feedback_ns = now;
        Ok(())
    }

    /// The next setpoint, waited for as `wait` says (in event mode no longer than the
    /// next idle feedback or the shutdown poll).
    fn receive(&self, wait: WaitMode) -> Result<Option<Setpoint>, RunError> {
        let receive_error = |reason: String| RunError::Receive {
            instance: self.instance.to_string(),
            reason,
        };
        match wait {
            WaitMode::Event => {
                let since = monotonic_ns().saturating_sub(self.last_feedback_ns);
                let until_idle = IDLE_PERIOD_NS.saturating_sub(since);
                let timeout = Duration::from_nanos(until_idle).min(SHUTDOWN_POLL_PERIOD);
                self.ports
                    .setpoints
                    .wait(timeout)
                    .map_err(|e| receive_error(e.to_string()))
            }
            WaitMode::Poll => {
                let sample = self
                    .ports
                    .setpoints
                    .try_recv()
                    .map_err(|e| receive_error(e.to_string()))?;
                if sample.is_none() {
                    std::hint::spin_loop();
                }
                Ok(sample)
            }
        }
    }

    /// Applies `setpoint` and publishes the feedback that answers it.
    fn answer(&mut self, setpoint: &Setpoint) -> Result<(), RunError> {
        let received_ns = monotonic_ns();
        self.report.setpoints_received += 1;
        let verdict = self
            .driver
            .apply(setpoint, received_ns)
            .map_err(|e| self.time_error(e))?;
        if verdict == SetpointVerdict::Applied {
            self.report.setpoints_applied += 1;
        } else {
            self.report.setpoints_rejected += 1;
        }
        let state = self.driver.read();
        let mut fb = feedback_from(
            &state,
            self.identity,
            setpoint.seq,
            setpoint.sent_ns,
            received_ns,
            verdict,
        );
        if self.publish(&mut fb) {
            self.report.feedback_published += 1;
        }
        self.last_feedback_ns = received_ns;
        Ok(())
    }

    /// Adds the drives, stamps `sent_ns` and sends `fb`; a failed send is counted, and
    /// the loop goes on (false).
    fn publish(&mut self, fb: &mut Feedback) -> bool {
        fb.drives = drive_reports(self.driver.drives());
        fb.sent_ns = monotonic_ns();
        if fb.fault_code != 0 {
            self.report.faulted_feedback += 1;
        }
        let ok = self.ports.feedback.send_and_notify(fb).is_ok();
        if !ok {
            self.report.feedback_failures += 1;
        }
        ok
    }
}
