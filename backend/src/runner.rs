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
use crate::backend::Backend;
use crate::driver::Driver;
use crate::error::RunError;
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
    let open_error = |what: &'static str, reason: String| RunError::Open {
        what,
        instance: instance.clone(),
        reason,
    };
    // One backend per instance: held until this function returns.
    let _owner = InstanceOwner::claim(&instance, Role::Backend)
        .map_err(|source| RunError::InstanceTaken { source })?;
    let node = Node::open_named(&instance, "armsim")
        .map_err(|e| open_error("iceoryx2 node", e.to_string()))?;
    let setpoints = TopicSubscriber::<Setpoint>::open(&node)
        .map_err(|e| open_error("setpoint subscriber", e.to_string()))?;
    let feedback = TopicPublisher::<Feedback>::open(&node)
        .map_err(|e| open_error("feedback publisher", e.to_string()))?;

    let identity = BackendIdentity {
        incarnation: new_incarnation_id(),
        setup_fingerprint: setup_fingerprint(&arm, &world),
        arm_fingerprint: arm_fingerprint(&arm),
        world_fingerprint: world_fingerprint(&world),
    };
    let mut driver = Driver::new(backend);
    driver.set_incarnation(identity.incarnation);
    let name = driver.name();
    let time_error = |source| RunError::Time {
        backend: name,
        source,
    };
    let mut driver = driver
        .start(BackendSetup::at_world_start(arm, world), monotonic_ns())
        .map_err(|source| RunError::Backend {
            backend: name,
            source,
        })?;

    let mut report = RunReport::default();
    let idle_period_ns = IDLE_FEEDBACK_PERIOD.as_nanos() as u64;
    let mut last_feedback_ns = 0u64;
    let publish = |fb: &mut Feedback, report: &mut RunReport| {
        fb.sent_ns = monotonic_ns();
        if fb.fault_code != 0 {
            report.faulted_feedback += 1;
        }
        let ok = feedback.send_and_notify(fb).is_ok();
        if !ok {
            report.feedback_failures += 1;
        }
        ok
    };

    while !shutdown.load(Ordering::Relaxed) {
        let now = monotonic_ns();
        if now.saturating_sub(last_feedback_ns) >= idle_period_ns {
            driver.advance_to(now).map_err(time_error)?;
            let state = driver.read();
            let mut fb = feedback_from(&state, identity, 0, 0, now, SetpointVerdict::Applied);
            fb.drives = drive_reports(driver.drives());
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
                setpoints.wait(timeout).map_err(|e| RunError::Receive {
                    instance: instance.clone(),
                    reason: e.to_string(),
                })?
            }
            WaitMode::Poll => {
                let sample = setpoints.try_recv().map_err(|e| RunError::Receive {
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
        let verdict = driver.apply(&setpoint, received_ns).map_err(time_error)?;
        if verdict == SetpointVerdict::Applied {
            report.setpoints_applied += 1;
        } else {
            report.setpoints_rejected += 1;
        }
        let state = driver.read();
        let mut fb = feedback_from(
            &state,
            identity,
            setpoint.seq,
            setpoint.sent_ns,
            received_ns,
            verdict,
        );
        fb.drives = drive_reports(driver.drives());
        if publish(&mut fb, &mut report) {
            report.feedback_published += 1;
        }
        last_feedback_ns = received_ns;
    }
    driver.deactivate();
    Ok(report)
}
