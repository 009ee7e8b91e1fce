//! One harness for every program that hosts armd and a backend in one process: `armctl demo`
//! and `armctl bench`, the soak, and the tests (`daemon/tests/zero_allocation.rs`, and the
//! end-to-end tests' process station, which takes its unprivileged flags from here).
//!
//! It sits above the daemon and the backend boundary and beside the client: armctl,
//! verification and the tests depend on it, and the daemon only as a dev-dependency (its
//! integration tests link the same daemon library the harness does).
//!
//! - [`StationSpec`]: what to host: instance, arm, world, backend, rate, real-time request,
//!   run folder. One translation into the daemon's [`DaemonConfig`] and the runner's
//!   [`RunConfig`].
//! - [`HostedStation`]: armd and the backend, each on a thread of its own, still talking over
//!   iceoryx2; started, waited for until the loop runs, and stopped daemon first.
//! - [`active_driver`]: a backend configured and activated at the world's start, for a caller
//!   that drives it on its own clock (the soak).
mod station;

pub use station::{
    active_driver, unprivileged_rt, wait_until_running, HostedBackend, HostedReport, HostedStation,
    ReadyError, StartError, StationSpec, StopError, UNPRIVILEGED_ARMD_FLAGS,
};
