//! How loud iceoryx2 is on the console.
use iceoryx2::prelude::{set_log_level, set_log_level_from_env_or, LogLevel};

/// Silences iceoryx2's warnings and infos: only its errors and fatal messages reach the
/// console. The environment variable `IOX2_LOG_LEVEL` (`trace`, `debug`, `info`, `warn`,
/// `error`, `fatal`), when set, wins, so a person debugging can turn it back up.
///
/// Call it once, early in `main`, before opening a [`Node`](crate::Node).
pub fn set_log_level_quiet() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// Sets iceoryx2's log level outright, ignoring `IOX2_LOG_LEVEL`.
pub fn set_log_level_exactly(level: LogLevel) {
    set_log_level(level);
}
