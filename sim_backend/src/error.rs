//! Errors of the simulator: one enum for the backend lifecycle, one for the
//! armsim process loop. Variants carry named fields saying what was wrong.
use thiserror::Error;

/// What a [`crate::Backend`] refuses to do, and why.
///
/// A *rejected setpoint* is not an error: it is reported as a
/// [`inchworm_protocol::SetpointVerdict`] and the arm holds. Errors here are
/// misuse of the lifecycle or an unusable setup.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BackendError {
    /// `read`, `write` or a pose query before `configure`.
    #[error("backend is not configured: `{operation}` needs `configure` first")]
    NotConfigured {
        /// The call that was refused.
        operation: &'static str,
    },
    /// `activate` on a backend that was never configured.
    #[error("`activate` before `configure`: the backend has no arm model or world yet")]
    ActivateBeforeConfigure,
    /// `configure` while active: deactivate first.
    #[error("`configure` while active: deactivate the backend first")]
    ConfigureWhileActive,
    /// `activate` on an already active backend.
    #[error("backend is already active")]
    AlreadyActive,
    /// `write` or `deactivate` while inactive.
    #[error("backend is not active: `{operation}` needs `activate` first")]
    NotActive {
        /// The call that was refused.
        operation: &'static str,
    },
    /// Time passed to the backend went backwards.
    #[error("time went backwards: previous {previous_ns} ns, now {now_ns} ns")]
    TimeWentBackwards {
        /// The latest time the backend had seen.
        previous_ns: u64,
        /// The earlier time it was handed.
        now_ns: u64,
    },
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
}

/// Why the armsim process loop ([`crate::run`]) stopped with an error.
#[derive(Debug, Error)]
pub enum SimError {
    /// The backend refused a lifecycle call.
    #[error("backend `{backend}`: {source}")]
    Backend {
        /// Which backend.
        backend: &'static str,
        /// What it refused.
        #[source]
        source: BackendError,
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
}
