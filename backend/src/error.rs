//! Errors of the boundary: one enum for the backend lifecycle and setup, one
//! for the runner. Variants carry named fields saying what was wrong.
//!
//! A *refused setpoint* is not an error (it is a verdict in the feedback and
//! the arm holds), and neither is a *fault* (it is reported in the feedback
//! and the backend keeps running). Errors here end the runner.
use std::sync::Arc;
use thiserror::Error;

/// Time handed to a backend went backwards (what advancing and applying a
/// setpoint can refuse; the order of calls is in the types).
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
#[error("time went backwards: previous {previous_ns} ns, now {now_ns} ns")]
pub struct TimeWentBackwards {
    /// The latest time the backend had seen.
    pub previous_ns: u64,
    /// The earlier time it was handed.
    pub now_ns: u64,
}

/// Why a backend cannot be configured or activated: a setup it cannot use,
/// a start it cannot make.
#[derive(Debug, Error, Clone)]
pub enum BackendError {
    /// `activate` at a time before one the backend was advanced to.
    #[error(transparent)]
    TimeWentBackwards(#[from] TimeWentBackwards),
    /// The world has no base to start on.
    #[error("world `{world}` has no bases: the arm needs one to start latched on")]
    WorldWithoutBases {
        /// Name of the world.
        world: String,
    },
    /// The initial support base index is not in the world.
    #[error("initial support base index {index} is not in world `{world}` ({count} bases)")]
    UnknownBase {
        /// The index asked for.
        index: usize,
        /// How many bases the world has.
        count: usize,
        /// Name of the world.
        world: String,
    },
    /// An initial joint value is not finite or outside its limits.
    #[error("initial joint {joint} = {value} rad is outside its limits {min}..{max} rad")]
    InitialJointOutsideLimits {
        /// Joint index in model numbering (0 = joint 1).
        joint: usize,
        /// The offending value.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// The initial roll is not finite.
    #[error("initial roll {roll} rad is not finite")]
    InitialRollNotFinite {
        /// The offending roll.
        roll: f64,
    },
    /// The backend cannot build its model from this setup (its own typed
    /// error says why: a link without mass, a bad motor gain, ...).
    #[error("backend `{backend}` cannot use this setup: {source}")]
    Model {
        /// Which backend.
        backend: &'static str,
        /// Its reason.
        #[source]
        source: Arc<dyn std::error::Error + Send + Sync>,
    },
}

/// Why the runner ([`crate::run`]) stopped with an error.
#[derive(Debug, Error)]
pub enum RunError {
    /// The backend refused its setup or its start.
    #[error("backend `{backend}`: {source}")]
    Backend {
        /// Which backend.
        backend: &'static str,
        /// What it refused.
        #[source]
        source: BackendError,
    },
    /// The clock handed to the backend went backwards.
    #[error("backend `{backend}`: {source}")]
    Time {
        /// Which backend.
        backend: &'static str,
        /// The two times.
        #[source]
        source: TimeWentBackwards,
    },
    /// An iceoryx2 service or port could not be opened.
    #[error("cannot open {what} for instance `{instance}`: {reason}")]
    Open {
        /// What was being opened (node, setpoint subscriber, ...).
        what: &'static str,
        /// The instance prefix.
        instance: String,
        /// The underlying error, as text.
        reason: String,
    },
    /// Receiving a setpoint or waiting for its event failed.
    #[error("cannot receive setpoints on instance `{instance}`: {reason}")]
    Receive {
        /// The instance prefix.
        instance: String,
        /// The underlying error, as text.
        reason: String,
    },
    /// Another backend already serves this instance (or the claim failed).
    #[error("{source}")]
    InstanceTaken {
        /// Who holds it, or why the claim failed.
        #[source]
        source: inchworm_protocol::OwnerError,
    },
}
