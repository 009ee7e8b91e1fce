//! What crosses between the control loop and the other threads: bounded,
//! lock-free crossbeam queues and atomics, filled before the loop starts. The
//! loop only pushes and pops; it never blocks on them.
use crate::r#loop::jog::JogOrder;
use crate::r#loop::step_machine::GoalEnd;
use crate::r#loop::supervision::ActiveFault;
use crate::records::telemetry::OutputHealth;
use crossbeam::queue::ArrayQueue;
use inchworm_kinematics::JointVector;
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::WalkPlan;
use inchworm_protocol::{
    DriveReports, EmergencyStopSource, EmergencyStopState, LatchHealth, PhaseCode, Reason,
};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// A planned goal on its way to the loop.
#[derive(Debug, Clone, Copy)]
pub struct GoalHandoff {
    pub goal_id: u64,
    pub plan: WalkPlan,
}

/// The loop's state as the command thread sees it (newest wins).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSnapshot {
    pub tick: u64,
    pub phase: PhaseCode,
    pub stance: Stance,
    /// Latch state as the backend reports it.
    pub latched: [bool; 2],
    pub latched_base: [i32; 2],
    /// The magnets the daemon commands on, per end.
    pub magnet_on: [bool; 2],
    pub q: JointVector,
    pub goal_id: Option<u64>,
    pub steps_done: u8,
    pub steps_total: u8,
    pub step_progress: f32,
    pub target_base: Option<usize>,
    pub missed_deadlines: u64,
    /// The backend's newest measured joints (`q` is the commanded ones).
    pub q_measured: JointVector,
    pub backend_alive: bool,
    pub feedback_age_ns: u64,
    pub backend_incarnation: u64,
    pub fault: Option<ActiveFault>,
    /// The backend's drives from its newest feedback (none for a simulator).
    pub drives: DriveReports,
    /// The emergency stop (`emergency_stop.rs`) and what set it off.
    pub estop: EmergencyStopState,
    pub estop_source: EmergencyStopSource,
    /// The backend's newest word on its brakes and its emergency-stop input.
    pub brakes_engaged: bool,
    pub estop_input: bool,
    /// A jog runs; why the newest stopped early (empty: it did not); its commands taken;
    /// the newest key-to-motion pair (the client's stamp, the first tick that moved).
    pub jog_active: bool,
    pub jog_stop: Reason,
    pub jog_commands: u64,
    pub jog_latency: (u64, u64),
    /// Each end's newest latch and its hold test (the step machine's).
    pub latch_health: [LatchHealth; 2],
}

/// Things that happened on the loop, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopEvent {
    GoalStarted {
        goal_id: u64,
    },
    GoalFinished(GoalEnd),
    Latched {
        end: usize,
        base: i32,
    },
    Unlatched {
        end: usize,
    },
    Fault {
        reason: Reason,
    },
    /// A latched fault was acknowledged by `reset`.
    FaultCleared,
    /// The emergency stop changed state.
    EmergencyStop {
        state: EmergencyStopState,
        source: EmergencyStopSource,
    },
}

pub struct Handoff {
    pub goals: ArrayQueue<GoalHandoff>,
    /// Jog commands on their way to the loop (with a collision check when it is new).
    pub jogs: ArrayQueue<JogOrder>,
    /// Collision checks the loop is done with, for the command thread to free.
    pub jog_checks_spent: ArrayQueue<Box<inchworm_planner::clearance::SphereCheck>>,
    pub snapshots: ArrayQueue<LoopSnapshot>,
    pub events: ArrayQueue<LoopEvent>,
    /// Set by the command thread when it accepts a goal, cleared by the loop when it ends.
    pub goal_busy: AtomicBool,
    pub stop_requested: AtomicBool,
    /// Set by the command thread on `reset`, taken by the loop.
    pub reset_requested: AtomicBool,
    /// Set by the command thread on `estop` and `estop --release`, taken by the loop.
    pub estop_requested: AtomicBool,
    pub estop_release_requested: AtomicBool,
    /// Events the loop could not queue (the queue was full); reported, never silent.
    pub events_dropped: AtomicU64,
    /// The write time of the stance record the loop adopted at start (0: none), for status.
    pub stance_record_unix_s: AtomicU64,
    /// Set by the loop once it has left.
    pub loop_finished: AtomicBool,
    /// The telemetry writer's health (the loop never touches it).
    pub output: OutputHealth,
    /// Goals accepted and ended, from the command thread to the telemetry writer for
    /// `run.mcap` (the loop never touches it).
    pub recorded_goals: ArrayQueue<inchworm_recording::GoalNote>,
}

/// Goals handed to the loop and not yet taken: one a goal at a time, and room for the next
/// while the loop takes the first (a third is refused `busy`).
pub const GOAL_QUEUE: usize = 2;
/// Loop snapshots for the command thread, which keeps the newest: a few ticks' worth, so a
/// command thread late by a tick or two still finds one.
pub const SNAPSHOT_QUEUE: usize = 8;
/// Loop events (goal ends, latches, faults) for the command thread, drained every 10 ms: at
/// 1 kHz about a second of one event per tick before any is dropped (and counted).
pub const EVENT_QUEUE: usize = 1024;
/// Jog commands from the command thread, taken once per tick: a burst of a few (a held key
/// repeating) waits, more are refused.
pub const JOG_QUEUE: usize = 8;
/// Collision checks the loop has replaced, handed back so the command thread frees them.
pub const JOG_CHECKS_SPENT_QUEUE: usize = 16;

impl Default for Handoff {
    fn default() -> Self {
        Handoff {
            goals: ArrayQueue::new(GOAL_QUEUE),
            jogs: ArrayQueue::new(JOG_QUEUE),
            jog_checks_spent: ArrayQueue::new(JOG_CHECKS_SPENT_QUEUE),
            snapshots: ArrayQueue::new(SNAPSHOT_QUEUE),
            events: ArrayQueue::new(EVENT_QUEUE),
            goal_busy: AtomicBool::new(false),
            stop_requested: AtomicBool::new(false),
            reset_requested: AtomicBool::new(false),
            estop_requested: AtomicBool::new(false),
            estop_release_requested: AtomicBool::new(false),
            events_dropped: AtomicU64::new(0),
            stance_record_unix_s: AtomicU64::new(0),
            loop_finished: AtomicBool::new(false),
            output: OutputHealth::default(),
            recorded_goals: ArrayQueue::new(64),
        }
    }
}

impl Handoff {
    /// Queues an event from the loop; counts it when the queue is full.
    pub fn push_event(&self, event: LoopEvent) {
        if self.events.push(event).is_err() {
            self.events_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The newest snapshot, dropping older ones.
    pub fn latest_snapshot(&self) -> Option<LoopSnapshot> {
        let mut newest = None;
        while let Some(s) = self.snapshots.pop() {
            newest = Some(s);
        }
        newest
    }
}
