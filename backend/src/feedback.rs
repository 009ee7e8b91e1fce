//! The wire form of a measured state: the one conversion from
//! [`MeasuredState`] to [`Feedback`].
use crate::state::{DriveReading, MeasuredState};
use inchworm_kinematics::JOINTS;
use inchworm_protocol::{DriveReport, DriveReports, FaultCode, Feedback, Reason, SetpointVerdict};

/// Who is answering: stamped into every feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BackendIdentity {
    /// Random per runner start, never 0.
    pub incarnation: u64,
    /// Fingerprint of the arm model and world the backend runs.
    pub setup_fingerprint: u64,
    /// Fingerprint of the arm model alone (says which part differs).
    pub arm_fingerprint: u64,
    /// Fingerprint of the world alone.
    pub world_fingerprint: u64,
}

/// The feedback answering setpoint `seq` (0: none) with `verdict`.
/// `sent_ns` is left 0 for the publisher to stamp. No allocation.
pub fn feedback_from(
    state: &MeasuredState,
    identity: BackendIdentity,
    seq: u64,
    setpoint_sent_ns: u64,
    received_ns: u64,
    verdict: SetpointVerdict,
) -> Feedback {
    let flag = |b: bool| b as u8;
    let [end0, end1] = state.ends;
    let base = |b: Option<usize>| b.map_or(-1, |i| i as i32);
    let mut fb = Feedback::empty();
    fb.magnet_on = [flag(end0.magnet_on), flag(end1.magnet_on)];
    fb.latched = [flag(end0.is_latched()), flag(end1.is_latched())];
    fb.latched_base = [base(end0.latched_base), base(end1.latched_base)];
    fb.verdict = verdict as u8;
    fb.latch_failed = [flag(end0.latch_failed), flag(end1.latch_failed)];
    (fb.fault_code, fb.fault_detail) = match state.fault {
        Some(fault) => (fault.code as u8, fault.detail),
        None => (FaultCode::None as u8, Reason::empty()),
    };
    fb.brakes_engaged = flag(state.brakes_engaged);
    fb.estop_input = flag(state.estop_input);
    fb.seq = seq;
    fb.setpoint_sent_ns = setpoint_sent_ns;
    fb.received_ns = received_ns;
    fb.backend_incarnation = identity.incarnation;
    fb.setup_fingerprint = identity.setup_fingerprint;
    fb.arm_fingerprint = identity.arm_fingerprint;
    fb.world_fingerprint = identity.world_fingerprint;
    fb.q = state.q.into();
    fb.qd = state.qd.into();
    fb.effort = state.effort.into();
    fb.coil_current_ma = [end0.coil_current_ma.into(), end1.coil_current_ma.into()];
    fb
}

/// The wire form of a backend's drives: none, or one report per joint.
pub fn drive_reports(drives: Option<[DriveReading; JOINTS]>) -> DriveReports {
    match drives {
        None => DriveReports::none(),
        Some(d) => DriveReports::of(
            d.map(|r| DriveReport::new(r.state, r.error_code, r.following_error_rad)),
        ),
    }
}
