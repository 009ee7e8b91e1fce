//! The Inchworm wire: payload types, service names under an instance prefix,
//! event ids, the protocol version, and thin iceoryx2 port wrappers so that
//! every part opens the services the same way.

pub mod error;
pub mod events;
pub mod payload;
pub mod ports;
pub mod services;
pub mod text;

pub use error::*;
pub use events::DaemonEvent;
pub use payload::*;
pub use ports::*;
pub use services::ServiceNames;
pub use text::FixedText;

/// Bumped on every incompatible payload change; peers refuse a mismatch.
pub const PROTOCOL_VERSION: u32 = 1;

/// Default instance name (service prefix).
pub const DEFAULT_INSTANCE: &str = "inchworm";
