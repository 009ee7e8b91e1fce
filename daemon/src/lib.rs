//! armd: the Inchworm control daemon as a library, so that `armctl demo` and
//! the tests can host it in-process. The binary in `main.rs` is a thin shell.
//!
//! The floor plan, one room per subsystem (plans come from the `inchworm-planner` crate):
//! - [`threads`]: starts the loop, command and telemetry threads together and stops them
//!   together ([`run`]); [`config`]: what they are configured with (`DaemonConfig`) and the
//!   control rates accepted (`config::rate_bound`).
//! - [`r#loop`]: the real-time loop thread: `control_loop` (the fixed-rate loop),
//!   `step_machine` (the step state machine), `supervision` (is the backend alive, restarted,
//!   faulted, following), `feedback_wait` (the wait for a setpoint's feedback), and
//!   `goals_and_state` (what crosses between the loop and the other threads: goals in,
//!   snapshots and events out, over lock-free queues and atomics), `emergency_stop`
//!   (`armctl estop`: decelerate at the limits, brake, release, reset) and `jog` (a joint
//!   or the free end with a deadman, checked against the limits and the solids).
//! - [`rt`]: real-time plumbing: `deadline_clock`, `rt_allocator` with its `block_pool`, and
//!   `rt_settings` (scheduling, CPU pinning, memory locking).
//! - [`service`]: the threads that serve clients: `command_service` (requests, status,
//!   events) and `planning_worker` (plans goals below the loop).
//! - [`records`]: what a run leaves behind: `telemetry`, `latency`, `histogram_files`,
//!   `run_folder`, `stance_record` (the stance kept for the next daemon), and `mcap_sink`
//!   (`run.mcap`, written from the telemetry records on the writer's thread).

pub mod config;
pub mod threads;

/// The real-time loop thread and what it runs. (`loop` is a Rust keyword, hence `r#loop`.)
pub mod r#loop {
    pub mod abort;
    pub mod control_loop;
    pub mod emergency_stop;
    pub mod feedback_wait;
    pub mod goals_and_state;
    pub mod jog;
    pub mod step_machine;
    pub mod supervision;
}

/// Real-time plumbing: deadlines, the pooling allocator, scheduling settings.
pub mod rt {
    pub mod block_pool;
    pub mod deadline_clock;
    pub mod rt_allocator;
    pub mod rt_settings;
}

/// The threads that serve clients: commands, status and events; goal planning.
pub mod service {
    pub mod command_service;
    pub mod planning_worker;
    pub mod sequence_runner;
    pub mod systemd_notify;
}

/// What a run writes: telemetry, latency histograms, the run folder, the stance record.
pub mod records {
    pub mod histogram_files;
    pub mod latch_trend;
    pub mod latency;
    pub mod mcap_sink;
    pub mod run_folder;
    pub mod sequence_record;
    pub mod stance_record;
    pub mod telemetry;
}

pub use config::{DaemonConfig, OutDir};
pub use threads::{run, DaemonError, DaemonReport, DaemonSummary};

// A base name that loads from a world file fits the wire whole (names are never cut).
const _: () =
    assert!(inchworm_kinematics::bounds::BASE_NAME_BYTES == inchworm_protocol::NAME_BYTES);
