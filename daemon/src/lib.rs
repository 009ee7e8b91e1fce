//! armd: the Inchworm control daemon as a library, so that `armctl demo` and
//! the tests can host it in-process. The binary in `main.rs` is a thin shell.
//!
//! Where things are:
//! - `control_loop`: the fixed-rate loop (deadlines in `deadline_clock`, the feedback wait in
//!   `feedback_wait`).
//! - `step_machine`: the step state machine (plans come from the `inchworm-planner` crate).
//! - `command_service`: the command thread (requests, status, events).
//! - `jog`: jogging a joint or the free end with a deadman, checked against limits and solids.
//! - `emergency_stop`: `armctl estop`: decelerate at the limits, brake, release, reset.
//! - `supervision`: is the backend alive, restarted, faulted, following; `config`: `DaemonConfig`.
//! - `handoff`: the lock-free queues between them; `telemetry`, `latency`,
//!   `histogram_files`: what the loop measures and where it goes.

pub mod block_pool;
pub mod command_service;
pub mod config;
pub mod control_loop;
pub mod daemon;
pub mod deadline_clock;
pub mod emergency_stop;
pub mod feedback_wait;
pub mod handoff;
pub mod histogram_files;
pub mod jog;
pub mod latency;
pub mod planning_worker;
pub mod rate_bound;
pub mod reason;
pub mod rt_allocator;
pub mod rt_settings;
pub mod run_folder;
pub mod stance_record;
pub mod step_machine;
pub mod supervision;
pub mod telemetry;

pub use config::{DaemonConfig, OutDir};
pub use daemon::{run, DaemonError, DaemonReport, DaemonSummary};

// A base name that loads from a world file fits the wire whole (names are never cut).
const _: () =
    assert!(inchworm_kinematics::bounds::BASE_NAME_BYTES == inchworm_protocol::NAME_BYTES);
