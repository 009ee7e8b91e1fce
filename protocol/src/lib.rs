//! The Inchworm wire: payload types, service names under an instance prefix,
//! event ids, the protocol version, and thin iceoryx2 port wrappers so that
//! every part opens the services the same way.
//!
//! Start with [`Node::open`], then open the ports a part needs:
//! [`TopicPublisher`] / [`TopicSubscriber`] for setpoints, feedback and status,
//! [`EventNotifier`] / [`EventListener`] for [`DaemonEvent`]s, and
//! [`CommandServer`] / [`CommandClient`] for commands. See [`ports`] for which calls
//! are real-time safe.

pub mod clock;
pub mod drives;
pub mod error;
pub mod events;
pub mod goal_id;
pub mod incarnation;
pub mod latch_health;
pub mod logging;
pub mod payload;
pub mod ports;
pub mod reason;
pub mod run_files;
pub mod sequence;
pub mod services;
pub mod text;
pub mod validation;
pub mod wait_mode;
pub mod wire_enum;

pub use clock::monotonic_ns;
pub use drives::{DriveReport, DriveReportError, DriveReports, DriveState};
pub use error::*;
pub use events::DaemonEvent;
pub use iceoryx2::prelude::LogLevel;
pub use incarnation::new_incarnation_id;
pub use latch_health::{HoldTestResult, LatchHealth};
pub use logging::{set_log_level_exactly, set_log_level_quiet};
pub use payload::*;
pub use ports::*;
pub use run_files::LATENCY_FIGURES;
pub use sequence::{
    SequenceItem, SequenceItemKind, SequenceRequest, SequenceState, SequenceStatus,
    MAX_SEQUENCE_ENTRIES, MAX_SEQUENCE_ITEMS, MAX_SEQUENCE_WAIT_S,
};
pub use services::ServiceNames;
pub use text::FixedText;
pub use validation::*;
pub use wait_mode::WaitMode;
pub use wire_enum::UnknownCode;

/// Bumped on every incompatible payload change; peers refuse a mismatch.
pub const PROTOCOL_VERSION: u32 = 9;

/// Default instance name (service prefix).
pub const DEFAULT_INSTANCE: &str = "inchworm";
