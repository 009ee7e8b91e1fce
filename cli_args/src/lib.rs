//! The command-line flags every Inchworm binary shares, defined once as clap `Args` and
//! flattened into each binary's command line (armd, armsim, armhw, armctl):
//! - [`InstanceArgs`] (`--instance`), [`VerboseArgs`] (`--verbose`), [`SetupArgs`]
//!   (`--arm`, `--world`, and their one loading, [`SetupArgs::load`]);
//! - [`BackendProcessArgs`]: what a backend process (armsim, armhw) takes, with `--wait`;
//! - [`with_chain`]: how every binary prints an error with its causes.
//!
//! Only flags and their loading: the backend boundary (`inchworm-backend`) runs what they
//! configure, and the daemon takes them without linking the boundary.

pub mod backend_process;
pub mod error_chain;
pub mod setup_args;

pub use backend_process::BackendProcessArgs;
pub use error_chain::with_chain;
pub use setup_args::{InstanceArgs, SetupArgs, SetupLoadError, VerboseArgs};
