//! The backend boundary: everything a backend plugs into, and nothing of any
//! one backend. The simulators (`inchworm-sim`, armsim) and the hardware
//! driver build on this crate; none depends on another backend.
//!
//! - [`Backend`]: a backend's options, which `configure` turns into its
//!   [`ConfiguredBackend`] (activate, advance to a time, read, write a typed
//!   [`BackendCommand`], hold, deactivate); [`SimulatorQueries`]: ground
//!   truth only a simulator has; [`AnyBackend`]: one chosen at run time.
//! - [`Driver`] → [`ConfiguredDriver`] → [`ActiveDriver`]: what stands in
//!   front of every backend, one type per lifecycle state; time, the one
//!   decoding of the wire ([`decode_setpoint`]), the watchdog.
//! - [`run`]: the runner over iceoryx2 (setpoints in, feedback out), with
//!   the non-fatal fault path ([`BackendFault`] in the feedback).
//! - `conformance` (feature `conformance`, for the backends' tests): the suite every
//!   backend passes, instantiated per backend with `conformance_suite!` and its
//!   `conformance::Tolerances`.
//! - [`Registry`]: backends chosen by name.
//! - [`run_until_signal`]: a backend as a process of its own (armsim, armhw),
//!   run until SIGINT or SIGTERM; its flags are in `inchworm-cli-args`.

pub mod backend;
pub mod command;
#[cfg(feature = "conformance")]
pub mod conformance;
pub mod driver;
pub mod error;
pub mod fault;
pub mod fault_reset;
pub mod feedback;
pub mod process;
pub mod registry;
pub mod runner;
pub mod setup;
pub mod state;

pub use backend::{AnyBackend, Backend, ConfiguredBackend, DynBackend, SimulatorQueries};
pub use command::{
    decode_setpoint, BackendCommand, JointCommand, MagnetCommand, SetpointRefusal, LIMIT_SLACK_RAD,
};
pub use driver::{ActiveDriver, ConfiguredDriver, Driver, DEFAULT_HOLD_TIMEOUT_NS};
pub use error::{BackendError, RunError, TimeWentBackwards};
pub use fault::BackendFault;
pub use fault_reset::ResetRequests;
pub use feedback::{drive_reports, feedback_from, BackendIdentity};
pub use process::run_until_signal;
pub use registry::{BackendEntry, Registry, UnknownBackend};
pub use runner::{run, RunConfig, RunReport, WaitMode, IDLE_FEEDBACK_PERIOD, SHUTDOWN_POLL_PERIOD};
pub use setup::{BackendSetup, InitialState};
pub use state::{DriveReading, EndState, MeasuredState};
