//! Zero-copy payloads. `#[repr(C)]`, fixed size, `Copy`, explicit type names.
//! Booleans travel as `u8` (0 or 1) so that every bit pattern is valid.
use crate::drives::DriveReports;
use crate::latch_health::LatchHealth;
use crate::sequence::{SequenceRequest, SequenceStatus};
use crate::text::FixedText;
use crate::wire_enum::UnknownCode;
use crate::PROTOCOL_VERSION;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

pub const JOINTS: usize = 7;
/// Longest base name on the wire (bytes).
pub const NAME_BYTES: usize = 32;
/// Longest reason text on the wire (bytes).
pub const REASON_BYTES: usize = 160;
/// Most bases in one `walk` goal.
pub const MAX_WALK_BASES: usize = 16;

pub type Name = FixedText<NAME_BYTES>;
pub type Reason = FixedText<REASON_BYTES>;

/// Daemon to backend, once per tick.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("inchworm::Setpoint")]
#[repr(C)]
pub struct Setpoint {
    pub version: u32,
    /// 1 = magnet on, per end (index 0 = end 0).
    pub magnet_on: [u8; 2],
    /// How many times the user's `reset` asked this daemon's backend to clear its fault
    /// (wrapping). A change from the previous setpoint of the same daemon incarnation is
    /// one request: a driver runs its fault-reset sequence; a simulator may ignore it.
    pub reset_seq: u16,
    pub seq: u64,
    /// CLOCK_MONOTONIC ns when the daemon sent it.
    pub sent_ns: u64,
    /// The sending daemon's incarnation id (random per process start, never 0).
    pub daemon_incarnation: u64,
    /// The backend incarnation this setpoint is meant for: the newest one the daemon has
    /// seen and resynchronised to (0: not stated). Another incarnation refuses it, so a
    /// restarted backend never chases a setpoint planned for the arm it replaced.
    pub backend_incarnation: u64,
    /// Fingerprint of the arm model and world the daemon runs (0: not stated).
    pub setup_fingerprint: u64,
    /// The arm's and the world's fingerprints apart, so that a mismatch can say which
    /// differs (0: not stated).
    pub arm_fingerprint: u64,
    pub world_fingerprint: u64,
    pub q: [f64; JOINTS],
    pub qd: [f64; JOINTS],
    pub qdd: [f64; JOINTS],
    /// 1 = engage every joint's holding brake (an emergency stop once the arm is at
    /// rest; 0 or 1, anything else is refused as malformed).
    pub brakes: u8,
    pub _brakes_pad: [u8; 7],
}

impl Setpoint {
    pub fn new(
        seq: u64,
        sent_ns: u64,
        q: [f64; JOINTS],
        qd: [f64; JOINTS],
        qdd: [f64; JOINTS],
        magnet_on: [bool; 2],
    ) -> Setpoint {
        Setpoint {
            version: PROTOCOL_VERSION,
            magnet_on: [magnet_on[0] as u8, magnet_on[1] as u8],
            reset_seq: 0,
            seq,
            sent_ns,
            daemon_incarnation: 0,
            backend_incarnation: 0,
            setup_fingerprint: 0,
            arm_fingerprint: 0,
            world_fingerprint: 0,
            q,
            qd,
            qdd,
            brakes: 0,
            _brakes_pad: [0; 7],
        }
    }
    pub fn magnet(&self, end: usize) -> bool {
        self.magnet_on[end] != 0
    }
    /// The brakes are commanded engaged.
    pub fn brakes_engaged(&self) -> bool {
        self.brakes != 0
    }
}

crate::wire_enum! {
    /// Why a backend refused a setpoint (it then holds).
    pub enum SetpointVerdict ("setpoint verdict") {
        Applied = 0 => "applied",
        RejectedNotFinite = 1 => "rejected: not finite",
        RejectedOutsideLimits = 2 => "rejected: outside the joint limits",
        RejectedVersion = 3 => "rejected: another protocol version",
        /// A field holds a value the wire does not allow (a magnet command other than 0 or 1).
        RejectedMalformed = 4 => "rejected: malformed",
        /// Meant for another incarnation of the backend (the daemon has not yet seen this one).
        RejectedStale = 5 => "rejected: stale",
    }
}

crate::wire_enum! {
    /// A fault a backend reports in its feedback and keeps running (non-fatal).
    /// `None` means healthy. The detail text travels beside it.
    pub enum FaultCode ("fault") {
        None = 0 => "none",
        /// A latched end let go without being told to (holding force exceeded, sensor lost).
        LatchDropped = 1 => "latch dropped",
        /// A joint drive faulted (following error, drive error code).
        DriveFault = 2 => "drive fault",
        /// Too many fieldbus frames lost in a row.
        BusLost = 3 => "bus lost",
        /// The measured joints strayed from the setpoint beyond the backend's bound.
        TrackingError = 4 => "tracking error",
        /// Setpoints from more than one daemon incarnation arrived.
        ConflictingDaemons = 5 => "conflicting daemons",
        /// The daemon's arm or world fingerprint differs from the backend's.
        SetupMismatch = 6 => "setup mismatch",
        /// Any other backend fault; the detail says what.
        Other = 255 => "backend fault",
    }
}

crate::wire_enum! {
    /// Why the daemon holds the arm and refuses goals, in its [`Status`]. `None`: no fault.
    pub enum DaemonFault ("daemon fault") {
        None = 0 => "none",
        /// No feedback from the backend within the daemon's feedback timeout.
        BackendLost = 1 => "backend lost",
        /// The backend reports a fault in its feedback (`Feedback::fault_code`).
        BackendFault = 2 => "backend fault",
        /// The measured joints strayed from the commanded ones beyond the model's bound.
        TrackingError = 3 => "tracking error",
        /// After a backend restart (or silence) its latches differ from what the daemon held;
        /// the daemon adopted the backend's state and waits for `reset`.
        LatchMismatch = 4 => "latch mismatch",
        /// The backend runs another arm or world.
        SetupMismatch = 5 => "setup mismatch",
    }
}

/// Backend to daemon, one per applied (or refused) setpoint.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("inchworm::Feedback")]
#[repr(C)]
pub struct Feedback {
    pub version: u32,
    /// 1 = magnet energised, per end.
    pub magnet_on: [u8; 2],
    /// 1 = latch confirmed, per end.
    pub latched: [u8; 2],
    /// Index of the base each end is latched to, -1 when not latched.
    pub latched_base: [i32; 2],
    /// A [`SetpointVerdict`] as u8.
    pub verdict: u8,
    /// 1 = the last latch attempt of that end failed (magnet on, outside envelope).
    pub latch_failed: [u8; 2],
    /// A [`FaultCode`] as u8 (0: healthy). The backend keeps running.
    pub fault_code: u8,
    /// 1 = every joint's holding brake is engaged.
    pub brakes_engaged: u8,
    /// 1 = the backend's own emergency-stop input is pressed (a hardware stop button);
    /// the daemon stops as for `armctl estop`.
    pub estop_input: u8,
    pub _pad: [u8; 2],
    /// Sequence number of the setpoint this answers.
    pub seq: u64,
    /// The setpoint's `sent_ns`, echoed.
    pub setpoint_sent_ns: u64,
    /// CLOCK_MONOTONIC ns when the backend took the setpoint.
    pub received_ns: u64,
    /// CLOCK_MONOTONIC ns when the backend sent this feedback.
    pub sent_ns: u64,
    /// The backend's incarnation id (random per process start, never 0).
    pub backend_incarnation: u64,
    /// Fingerprint of the arm model and world the backend runs (0: not stated).
    pub setup_fingerprint: u64,
    /// The arm's and the world's fingerprints apart (0: not stated).
    pub arm_fingerprint: u64,
    pub world_fingerprint: u64,
    pub q: [f64; JOINTS],
    pub qd: [f64; JOINTS],
    /// Measured joint efforts (N m); 0 where the backend has none.
    pub effort: [f64; JOINTS],
    /// Each end's measured coil current (mA); 0 where the backend senses none. Whether
    /// it is up to holding is the backend's word, `magnet_on`.
    pub coil_current_ma: [f64; 2],
    /// What the fault is, for a person (empty when healthy).
    pub fault_detail: Reason,
    /// The joint drives, when the backend has them (`count` 0 when not).
    pub drives: DriveReports,
}

impl Feedback {
    /// A healthy feedback of this version with every other field zero, both ends
    /// free (`latched_base` -1): the start for a backend or a test to fill in.
    pub fn empty() -> Feedback {
        Feedback {
            version: PROTOCOL_VERSION,
            magnet_on: [0; 2],
            latched: [0; 2],
            latched_base: [-1; 2],
            verdict: SetpointVerdict::Applied as u8,
            latch_failed: [0; 2],
            fault_code: FaultCode::None as u8,
            brakes_engaged: 0,
            estop_input: 0,
            _pad: [0; 2],
            seq: 0,
            setpoint_sent_ns: 0,
            received_ns: 0,
            sent_ns: 0,
            backend_incarnation: 0,
            setup_fingerprint: 0,
            arm_fingerprint: 0,
            world_fingerprint: 0,
            q: [0.0; JOINTS],
            qd: [0.0; JOINTS],
            effort: [0.0; JOINTS],
            coil_current_ma: [0.0; 2],
            fault_detail: Reason::empty(),
            drives: DriveReports::none(),
        }
    }
    pub fn is_latched(&self, end: usize) -> bool {
        self.latched[end] != 0
    }
    /// The verdict; an unknown byte is an error (see [`Feedback::validate`]).
    pub fn verdict(&self) -> Result<SetpointVerdict, UnknownCode> {
        SetpointVerdict::try_from(self.verdict)
    }
    /// The fault; an unknown byte is an error (see [`Feedback::validate`]).
    pub fn fault(&self) -> Result<FaultCode, UnknownCode> {
        FaultCode::try_from(self.fault_code)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum CommandKind {
    Step = 1,
    Walk = 2,
    Stop = 3,
    /// Acknowledge a latched fault (latch mismatch, tracking error) once its cause is gone;
    /// after an emergency stop's release, release the brakes.
    Reset = 4,
    /// Emergency stop (category 1): decelerate at the acceleration limits, then brake.
    EmergencyStop = 5,
    /// Release an emergency stop (the brakes stay on until `Reset`).
    EmergencyStopRelease = 6,
    /// Jog one joint (`Command::jog`: `joint`, `velocity[0]`), good for 200 ms.
    JogJoint = 7,
    /// Jog the free end (`Command::jog`: `velocity` linear then angular, `frame`),
    /// good for 200 ms.
    JogCartesian = 8,
    /// Run a sequence (`Command::sequence`); the daemon owns it once accepted.
    SequenceRun = 9,
    /// Go on from the checkpoint the running sequence holds at.
    Proceed = 10,
}

impl CommandKind {
    /// The command as armctl names it, for logs and refusals.
    pub fn name(self) -> &'static str {
        match self {
            CommandKind::Step => "step",
            CommandKind::Walk => "walk",
            CommandKind::Stop => "stop",
            CommandKind::Reset => "reset",
            CommandKind::EmergencyStop => "estop",
            CommandKind::EmergencyStopRelease => "estop --release",
            CommandKind::JogJoint => "jog joint",
            CommandKind::JogCartesian => "jog cartesian",
            CommandKind::SequenceRun => "sequence run",
            CommandKind::Proceed => "proceed",
        }
    }
}

crate::wire_enum! {
    /// The frame a Cartesian jog's velocities are given in.
    pub enum JogFrameCode ("jog frame") {
        World = 0 => "world",
        /// The free end's own frame.
        End = 1 => "end",
    }
}

/// A jog's request, in a [`Command`] of kind `JogJoint` or `JogCartesian`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("inchworm::JogRequest")]
#[repr(C)]
pub struct JogRequest {
    /// The joint, 1 to 7 (joint jog; 0 otherwise).
    pub joint: u8,
    /// A [`JogFrameCode`] (Cartesian jog).
    pub frame: u8,
    pub _pad: [u8; 6],
    /// The client's CLOCK_MONOTONIC when it sent the command (ns; 0: not stated), for
    /// the key-to-motion latency.
    pub sent_ns: u64,
    /// Joint jog: `[0]` the speed (rad/s). Cartesian: linear (m/s) then angular (rad/s).
    pub velocity: [f64; 6],
}

impl JogRequest {
    pub fn none() -> JogRequest {
        JogRequest {
            joint: 0,
            frame: 0,
            _pad: [0; 6],
            sent_ns: 0,
            velocity: [0.0; 6],
        }
    }
}

/// A goal request that cannot be put on the wire as given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GoalRequestError {
    #[error(
        "base name `{name}` is {len} bytes, longer than the {limit}-byte limit of a base name"
    )]
    NameTooLong {
        name: String,
        len: usize,
        limit: usize,
    },
    #[error("a goal takes 1 to {max} bases, got {count}")]
    BaseCount { count: usize, max: usize },
}

/// Client to daemon (request-response request).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("inchworm::Command")]
#[repr(C)]
pub struct Command {
    pub version: u32,
    /// A [`CommandKind`] as u8; anything else is refused as malformed.
    pub kind: u8,
    pub base_count: u8,
    pub _pad: [u8; 2],
    pub bases: [Name; MAX_WALK_BASES],
    /// What a jog asks for (kinds `JogJoint` and `JogCartesian`; empty otherwise).
    pub jog: JogRequest,
    /// The sequence to run (kind `SequenceRun`; empty otherwise).
    pub sequence: SequenceRequest,
}

impl Command {
    fn empty(kind: CommandKind) -> Command {
        Command {
            version: PROTOCOL_VERSION,
            kind: kind as u8,
            base_count: 0,
            _pad: [0; 2],
            bases: [Name::empty(); MAX_WALK_BASES],
            jog: JogRequest::none(),
            sequence: SequenceRequest::none(),
        }
    }
    /// Run `sequence` (built by the planner's `Sequence::to_wire`).
    pub fn sequence_run(sequence: SequenceRequest) -> Command {
        let mut c = Command::empty(CommandKind::SequenceRun);
        c.sequence = sequence;
        c
    }
    /// Go on from the running sequence's checkpoint.
    pub fn proceed() -> Command {
        Command::empty(CommandKind::Proceed)
    }
    /// Jog joint `joint` (1 to 7) at `speed` (rad/s), stamped `sent_ns`.
    pub fn jog_joint(joint: u8, speed: f64, sent_ns: u64) -> Command {
        let mut c = Command::empty(CommandKind::JogJoint);
        c.jog.joint = joint;
        c.jog.velocity[0] = speed;
        c.jog.sent_ns = sent_ns;
        c
    }
    /// Jog the free end at `linear` (m/s) and `angular` (rad/s) in `frame`.
    pub fn jog_cartesian(
        linear: [f64; 3],
        angular: [f64; 3],
        frame: JogFrameCode,
        sent_ns: u64,
    ) -> Command {
        let mut c = Command::empty(CommandKind::JogCartesian);
        c.jog.frame = frame as u8;
        c.jog.velocity = [
            linear[0], linear[1], linear[2], angular[0], angular[1], angular[2],
        ];
        c.jog.sent_ns = sent_ns;
        c
    }
    pub fn stop() -> Command {
        Command::empty(CommandKind::Stop)
    }
    pub fn reset() -> Command {
        Command::empty(CommandKind::Reset)
    }
    pub fn emergency_stop() -> Command {
        Command::empty(CommandKind::EmergencyStop)
    }
    pub fn emergency_stop_release() -> Command {
        Command::empty(CommandKind::EmergencyStopRelease)
    }
    /// A step onto `base`; a name longer than [`NAME_BYTES`] is refused, never cut.
    pub fn step(base: &str) -> Result<Command, GoalRequestError> {
        Command::goal(CommandKind::Step, &[base])
    }
    /// A walk over 1 to [`MAX_WALK_BASES`] bases, each name whole.
    pub fn walk(bases: &[&str]) -> Result<Command, GoalRequestError> {
        Command::goal(CommandKind::Walk, bases)
    }
    fn goal(kind: CommandKind, bases: &[&str]) -> Result<Command, GoalRequestError> {
        if bases.is_empty() || bases.len() > MAX_WALK_BASES {
            return Err(GoalRequestError::BaseCount {
                count: bases.len(),
                max: MAX_WALK_BASES,
            });
        }
        let mut c = Command::empty(kind);
        for (slot, b) in c.bases.iter_mut().zip(bases) {
            *slot = Name::checked(b).map_err(|e| GoalRequestError::NameTooLong {
                name: b.to_string(),
                len: e.len,
                limit: e.limit,
            })?;
        }
        c.base_count = bases.len() as u8;
        Ok(c)
    }
    pub fn kind(&self) -> Option<CommandKind> {
        match self.kind {
            1 => Some(CommandKind::Step),
            2 => Some(CommandKind::Walk),
            3 => Some(CommandKind::Stop),
            4 => Some(CommandKind::Reset),
            5 => Some(CommandKind::EmergencyStop),
            6 => Some(CommandKind::EmergencyStopRelease),
            7 => Some(CommandKind::JogJoint),
            8 => Some(CommandKind::JogCartesian),
            9 => Some(CommandKind::SequenceRun),
            10 => Some(CommandKind::Proceed),
            _ => None,
        }
    }
    pub fn base_names(&self) -> &[Name] {
        &self.bases[..(self.base_count as usize).min(MAX_WALK_BASES)]
    }
}

/// Daemon to client (request-response response).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("inchworm::CommandResponse")]
#[repr(C)]
pub struct CommandResponse {
    pub version: u32,
    /// 1 = accepted.
    pub accepted: u8,
    /// Why it was refused, an [`AbortCause`] as u8 (0 when accepted).
    pub cause: u8,
    pub _pad: [u8; 2],
    /// Id of the accepted goal (0 when rejected).
    pub goal_id: u64,
    pub reason: Reason,
}

impl CommandResponse {
    pub fn accepted(goal_id: u64) -> CommandResponse {
        CommandResponse {
            version: PROTOCOL_VERSION,
            accepted: 1,
            cause: AbortCause::None as u8,
            _pad: [0; 2],
            goal_id,
            reason: Reason::empty(),
        }
    }
    /// Refused for `cause`, with `reason` for people.
    pub fn rejected(cause: AbortCause, reason: &str) -> CommandResponse {
        CommandResponse {
            version: PROTOCOL_VERSION,
            accepted: 0,
            cause: cause as u8,
            _pad: [0; 2],
            goal_id: 0,
            reason: Reason::new(reason),
        }
    }
    /// Why it was refused ([`AbortCause::None`] when accepted); an unknown byte is an
    /// error.
    pub fn cause(&self) -> Result<AbortCause, UnknownCode> {
        AbortCause::try_from(self.cause)
    }
    pub fn is_accepted(&self) -> bool {
        self.accepted != 0
    }
}

crate::wire_enum! {
    /// Phase of the step state machine, on the wire.
    pub enum PhaseCode ("phase") {
        Idle = 0 => "idle",
        Release = 1 => "release",
        Retreat = 2 => "retreat",
        Transfer = 3 => "transfer",
        Approach = 4 => "approach",
        Latch = 5 => "latch",
        BackOff = 6 => "back-off",
        DoubleSupport = 7 => "double-support",
        SupportSwap = 8 => "support-swap",
        Stopping = 9 => "stopping",
        /// The daemon runs but its backend has not answered yet.
        WaitingForBackend = 10 => "waiting-for-backend",
    }
}

crate::wire_enum! {
    /// Where the daemon's emergency stop stands, in its [`Status`].
    pub enum EmergencyStopState ("emergency stop state") {
        /// No emergency stop.
        Clear = 0 => "clear",
        /// Stopped, every joint decelerating at its acceleration limit.
        Stopping = 1 => "stopping",
        /// At rest with the brakes engaged; goals refused until released and reset.
        Braked = 2 => "braked",
        /// Released (`armctl estop --release`); brakes still on until `armctl reset`.
        Released = 3 => "released",
    }
}

crate::wire_enum! {
    /// What set off the emergency stop.
    pub enum EmergencyStopSource ("emergency stop source") {
        None = 0 => "none",
        /// `armctl estop` (or the live view's button).
        Command = 1 => "armctl estop",
        /// The backend's own emergency-stop input (`Feedback::estop_input`).
        BackendInput = 2 => "the backend's emergency-stop input",
    }
}

crate::wire_enum! {
    /// How a goal ended, on the wire.
    pub enum OutcomeCode ("outcome") {
        None = 0 => "none",
        Succeeded = 1 => "succeeded",
        Rejected = 2 => "rejected",
        Aborted = 3 => "aborted",
    }
}

crate::wire_enum! {
    /// Why a goal ended without succeeding, on the wire beside the text for people
    /// (the text carries the values: which base, how many ms). Every goal that is
    /// aborted, or rejected once it was taken, has exactly one; a client tells causes
    /// apart by this code, never by parsing the text. `None` for a goal that succeeded.
    pub enum AbortCause ("abort cause") {
        None = 0 => "none",
        /// `armctl stop` (the goal ended at rest, or between two steps).
        StoppedByRequest = 1 => "stopped-by-request",
        /// armd was told to exit (SIGINT, SIGTERM) with the goal running or planned.
        Shutdown = 2 => "shutdown",
        /// No feedback from the backend within the daemon's feedback timeout.
        BackendLost = 3 => "backend-lost",
        /// A new backend incarnation, feedback after a silence, or a backend fault
        /// cleared: the arm is held where the backend says it is.
        BackendResync = 4 => "backend-resync",
        /// The backend runs another arm or world than the daemon.
        SetupMismatch = 5 => "setup-mismatch",
        /// The backend reports a fault (a drive, the bus).
        BackendFault = 6 => "backend-fault",
        /// A joint is farther from its setpoint than the tracking bound, or the
        /// backend reports a tracking error.
        TrackingError = 7 => "tracking-error",
        /// The backend's latches are not the daemon's stance.
        LatchMismatch = 8 => "latch-mismatch",
        /// A latch let go under load.
        LatchDropped = 9 => "latch-dropped",
        /// The free end did not latch on its target within the attempts allowed.
        LatchNotConfirmed = 10 => "latch-not-confirmed",
        /// The support end is not confirmed latched, so the release was refused.
        SupportNotLatched = 11 => "support-not-latched",
        /// The swing end's unlatch was not confirmed in time.
        UnlatchNotConfirmed = 12 => "unlatch-not-confirmed",
        /// Inverse kinematics failed on a Cartesian move in flight.
        IkFailed = 13 => "ik-failed",
        /// A step of the goal has no plan.
        NoPlan = 14 => "no-plan",
        /// The backend refused a setpoint.
        SetpointRefused = 15 => "setpoint-refused",
        /// The loop ended the goal without saying why (a defect).
        NoOutcome = 16 => "no-outcome",
        /// A goal was already running or waiting for the loop.
        Busy = 17 => "busy",
        /// The arm's stance changed between the plan and its start.
        StanceChanged = 18 => "stance-changed",
        /// The planner refused the goal (out of reach, blocked, no path, ...).
        PlanRefused = 19 => "plan-refused",
        /// The daemon holds a fault that `armctl reset` must acknowledge first.
        FaultActive = 20 => "fault-active",
        /// The daemon's backend is not running (no live feedback yet).
        BackendNotRunning = 21 => "backend-not-running",
        /// The request could not be read: wrong version, malformed, unknown base.
        BadRequest = 22 => "bad-request",
        /// An emergency stop ended the goal, or stands and refuses it (`armctl estop
        /// --release`, then `armctl reset`).
        EmergencyStop = 23 => "emergency-stop",
        /// A jog was refused or stopped short (a joint limit, a contact, the stance
        /// changed, no collision check, a fault).
        JogRefused = 24 => "jog-refused",
        /// The new latch failed its hold test (the sensor let go, or the backend
        /// reported it torn, under the test's pull): the old support was kept.
        HoldTestFailed = 25 => "hold-test-failed",
        /// `armctl stop` ended a sequence (the status's sequence entry names where).
        StoppedInSequence = 26 => "stopped-in-sequence",
        /// The daemon that ran a sequence ended before it did; it is not resumed.
        InterruptedByRestart = 27 => "interrupted-by-restart",
        /// `armctl proceed` with no sequence holding at a checkpoint.
        NotAtCheckpoint = 28 => "not-at-checkpoint",
    }
}

/// Daemon to clients, published continuously.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("inchworm::Status")]
#[repr(C)]
pub struct Status {
    pub version: u32,
    /// A [`PhaseCode`] as u8.
    pub phase: u8,
    /// Index of the support end (0 or 1).
    pub support_end: u8,
    /// 1 = latched, per end.
    pub latched: [u8; 2],
    /// Base index per end, -1 when free.
    pub latched_base: [i32; 2],
    /// Outcome of the last finished goal (an [`OutcomeCode`]).
    pub last_outcome: u8,
    /// 1 = a goal is active.
    pub goal_active: u8,
    /// Steps of the active goal done / total.
    pub steps_done: u8,
    pub steps_total: u8,
    /// Progress of the active step in [0, 1].
    pub step_progress: f32,
    pub tick: u64,
    pub missed_deadlines: u64,
    /// Roll of the support end about its base's axis (rad): with `support_end`
    /// and `latched_base` it places the arm in the station.
    pub support_roll: f64,
    pub active_goal_id: u64,
    pub last_goal_id: u64,
    /// The commanded joints (the setpoint the daemon sends).
    pub q: [f64; JOINTS],
    /// Base the active step is heading to.
    pub target_base: Name,
    /// Name of the base each end is latched on (empty when free).
    pub latched_base_names: [Name; 2],
    pub last_reason: Reason,
    /// Why the last finished goal did not succeed, an [`AbortCause`] as u8 (0: it
    /// succeeded, or no goal has finished); `last_reason` is its text.
    pub last_cause: u8,
    /// The publishing daemon's incarnation id (random per process start, never 0).
    pub daemon_incarnation: u64,
    /// The backend's incarnation id from its newest feedback (0: not stated).
    pub backend_incarnation: u64,
    /// The measured joints from the backend's newest feedback.
    pub q_measured: [f64; JOINTS],
    /// Age of the backend's newest feedback (ms).
    pub feedback_age_ms: u32,
    /// 1 = the backend answers (feedback younger than the daemon's feedback timeout).
    pub backend_alive: u8,
    /// The active fault, a [`DaemonFault`] as u8 (0: none). While one is active the arm
    /// holds and goals are rejected.
    pub fault_code: u8,
    /// 1 = the daemon commands the end's magnet on, per end (with `latched`, the
    /// magnet's state: off, on, latched).
    pub magnet_on: [u8; 2],
    /// What the active fault is, for a person (empty when none).
    pub fault_detail: Reason,
    /// Records the daemon could not write (a full disk); 0 when all is well.
    pub records_unwritten: u64,
    /// The daemon's first failure to write its records (empty when none).
    pub output_fault: Reason,
    /// Fingerprints of the arm and world the daemon plans with (0: not stated), so that
    /// a client planning for it (`armctl plan`, `route`) can refuse another setup.
    pub arm_fingerprint: u64,
    pub world_fingerprint: u64,
    /// The daemon's loop rate (Hz): its plans are rehearsed at one tick per 1/rate.
    pub rate_hz: f64,
    /// The backend's joint drives from its newest feedback (`count` 0: it has none).
    pub drives: DriveReports,
    /// When the stance record this daemon adopted at start was written (seconds since
    /// 1970); 0: it took no stance from a record.
    pub stance_record_unix_s: u64,
    /// An [`EmergencyStopState`] as u8.
    pub estop: u8,
    /// An [`EmergencyStopSource`] as u8 (what set the present or last emergency stop off).
    pub estop_source: u8,
    /// 1 = the backend reports its brakes engaged.
    pub brakes_engaged: u8,
    /// 1 = the backend's emergency-stop input is pressed.
    pub estop_input: u8,
    /// 1 = a jog runs (moving, or decelerating to its hold).
    pub jog_active: u8,
    pub _estop_pad: [u8; 3],
    /// Jog commands the loop has taken.
    pub jog_commands: u64,
    /// The newest jog that set the arm moving from rest: the client's stamp of its
    /// command and the loop's CLOCK_MONOTONIC of the first tick that moved (ns; 0: none).
    pub jog_sent_ns: u64,
    pub jog_moved_ns: u64,
    /// Why the newest jog stopped before its commands did (empty: it did not).
    pub jog_stop: Reason,
    /// Each end's newest latch: its time to latch and its hold test.
    pub latch_health: [LatchHealth; 2],
    /// The newest sequence: its entry, its next checkpoint, how it ended.
    pub sequence: SequenceStatus,
    /// When the daemon published this status, CLOCK_MONOTONIC of its host (ns): a
    /// reader on that host (armgw) tells its age from it.
    pub published_ns: u64,
}

impl Status {
    /// A status of this version with every field zero, both ends free (`latched_base`
    /// -1): the start for the daemon or a test to fill in.
    pub fn empty() -> Status {
        Status {
            version: PROTOCOL_VERSION,
            phase: PhaseCode::Idle as u8,
            support_end: 0,
            latched: [0; 2],
            latched_base: [-1; 2],
            last_outcome: OutcomeCode::None as u8,
            goal_active: 0,
            steps_done: 0,
            steps_total: 0,
            step_progress: 0.0,
            tick: 0,
            missed_deadlines: 0,
            support_roll: 0.0,
            active_goal_id: 0,
            last_goal_id: 0,
            q: [0.0; JOINTS],
            target_base: Name::empty(),
            latched_base_names: [Name::empty(); 2],
            last_reason: Reason::empty(),
            last_cause: AbortCause::None as u8,
            daemon_incarnation: 0,
            backend_incarnation: 0,
            q_measured: [0.0; JOINTS],
            feedback_age_ms: 0,
            backend_alive: 0,
            fault_code: DaemonFault::None as u8,
            magnet_on: [0; 2],
            fault_detail: Reason::empty(),
            records_unwritten: 0,
            output_fault: Reason::empty(),
            arm_fingerprint: 0,
            world_fingerprint: 0,
            rate_hz: 0.0,
            drives: DriveReports::none(),
            stance_record_unix_s: 0,
            estop: EmergencyStopState::Clear as u8,
            estop_source: EmergencyStopSource::None as u8,
            brakes_engaged: 0,
            estop_input: 0,
            jog_active: 0,
            _estop_pad: [0; 3],
            jog_commands: 0,
            jog_sent_ns: 0,
            jog_moved_ns: 0,
            jog_stop: Reason::empty(),
            latch_health: [LatchHealth::none(); 2],
            sequence: SequenceStatus::none(),
            published_ns: 0,
        }
    }
    /// The emergency stop's state; an unknown byte is an error.
    pub fn estop(&self) -> Result<EmergencyStopState, UnknownCode> {
        EmergencyStopState::try_from(self.estop)
    }
    /// What set the emergency stop off; an unknown byte is an error.
    pub fn estop_source(&self) -> Result<EmergencyStopSource, UnknownCode> {
        EmergencyStopSource::try_from(self.estop_source)
    }
    /// The active fault; an unknown byte is an error.
    pub fn fault(&self) -> Result<DaemonFault, UnknownCode> {
        DaemonFault::try_from(self.fault_code)
    }
    /// The step machine's phase; an unknown byte is an error.
    pub fn phase(&self) -> Result<PhaseCode, UnknownCode> {
        PhaseCode::try_from(self.phase)
    }
    /// The daemon's control loop runs (it answers, and publishes status, already while
    /// it waits for its backend; goals are taken only once this holds).
    pub fn loop_running(&self) -> bool {
        matches!(self.phase(), Ok(p) if p != PhaseCode::WaitingForBackend)
    }
    /// How the last goal ended; an unknown byte is an error.
    pub fn last_outcome(&self) -> Result<OutcomeCode, UnknownCode> {
        OutcomeCode::try_from(self.last_outcome)
    }
    /// Why the last goal did not succeed; an unknown byte is an error.
    pub fn last_cause(&self) -> Result<AbortCause, UnknownCode> {
        AbortCause::try_from(self.last_cause)
    }
}
