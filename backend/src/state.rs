//! What `read` reports: what a real arm can measure. Nothing here is an
//! oracle (world poses, free floating: see [`crate::SimulatorQueries`]).
use crate::fault::BackendFault;
use inchworm_kinematics::{ArmEnd, JointVector};
use inchworm_protocol::DriveState;

/// One joint drive of a backend that has drives (a CiA 402 servo drive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveReading {
    /// Its power state.
    pub state: DriveState,
    /// Its error code (0x603F); 0 when none.
    pub error_code: u16,
    /// Target minus actual position (rad of joint motion).
    pub following_error_rad: f64,
}

/// The measured state of one arm end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EndState {
    /// The electromagnet is energised.
    pub magnet_on: bool,
    /// The base this end is latched to (confirmed), if any.
    pub latched_base: Option<usize>,
    /// The last latch attempt of this end failed: the magnet was on for the
    /// settle time with the end outside every capture envelope. Cleared by a
    /// new attempt (magnet switched on again) or a confirmed latch.
    pub latch_failed: bool,
    /// The measured coil current (mA); 0 where the backend senses none.
    pub coil_current_ma: u16,
}

impl EndState {
    /// The end is latched to some base.
    pub fn is_latched(&self) -> bool {
        self.latched_base.is_some()
    }
}

/// The measured state, at the time the backend was last advanced to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredState {
    /// The time this state is valid at (ns, the caller's clock).
    pub time_ns: u64,
    /// Joint positions, model numbering (radians).
    pub q: JointVector,
    /// Joint velocities (rad/s).
    pub qd: JointVector,
    /// Joint efforts (N m); zero where the backend models none.
    pub effort: JointVector,
    /// Per end, index 0 = end 0.
    pub ends: [EndState; 2],
    /// The standing fault, if any (the backend keeps running).
    pub fault: Option<BackendFault>,
    /// Every joint's holding brake is engaged (the joints hold where they are).
    pub brakes_engaged: bool,
    /// The backend's own emergency-stop input is pressed (a stop button wired to it).
    pub estop_input: bool,
}

impl MeasuredState {
    /// The state of one end.
    pub fn end(&self, end: ArmEnd) -> &EndState {
        &self.ends[end.index()]
    }
}
