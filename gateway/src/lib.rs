//! The arm's status, events and commands across hosts, over zenoh: `armgw` (the
//! gateway beside armd) and the ground end armctl uses for `--connect`.
//!
//! What crosses: [`wire`] (status envelopes, events, command requests and replies) on
//! the keys of [`keys`]; who may send what: [`roles`]; how the link is protected and
//! who may touch which key: [`zenoh_config`]. The setpoint and feedback path never
//! leaves the arm's host: the gateway is one more local client of the daemon.
pub mod bridge;
pub mod ground;
pub mod keys;
pub mod roles;
pub mod wire;
pub mod zenoh_config;

pub use bridge::HEARTBEAT;
pub use ground::{EventWatch, GroundError, GroundLink, Received};
pub use keys::Keys;
pub use roles::{Role, Roles};
pub use wire::StatusEnvelope;
pub use zenoh_config::{Security, TlsFiles};
