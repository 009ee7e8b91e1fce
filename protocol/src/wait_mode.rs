//! How a process waits for the samples it serves: on the ready event, or by polling.

/// How the backend runner waits for setpoints (and the bench's bare round trip for pings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaitMode {
    /// Sleep on the setpoint ready event (with a timeout).
    #[default]
    Event,
    /// Busy-poll the setpoint subscriber (one core at 100%).
    Poll,
}

impl WaitMode {
    /// Every mode, in the order the command line lists them.
    pub const ALL: [WaitMode; 2] = [WaitMode::Event, WaitMode::Poll];

    /// The name used on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            WaitMode::Event => "event",
            WaitMode::Poll => "poll",
        }
    }

    /// The mode of that name.
    pub fn from_name(name: &str) -> Option<WaitMode> {
        WaitMode::ALL.into_iter().find(|m| m.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_is_found_by_its_name_and_no_other_name_is() {
        for mode in WaitMode::ALL {
            assert_eq!(WaitMode::from_name(mode.name()), Some(mode));
        }
        assert_eq!(WaitMode::from_name("Event"), None);
    }
}
