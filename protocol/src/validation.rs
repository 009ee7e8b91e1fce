//! Checks a receiver runs on a payload before acting on it: the protocol version, finite
//! numbers, flags that are 0 or 1, known codes. No allocation: the errors are `Copy`.
use crate::payload::{
    Command, CommandKind, CommandResponse, Feedback, Setpoint, Status, JOINTS, MAX_WALK_BASES,
};
use crate::PROTOCOL_VERSION;

/// Why a [`Setpoint`] is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SetpointError {
    /// Sent by a peer of another protocol version.
    #[error("setpoint has protocol version {found}, expected {expected}")]
    Version {
        /// The version in the payload.
        found: u32,
        /// Our version.
        expected: u32,
    },
    /// A position, velocity or acceleration is NaN or infinite.
    #[error("setpoint {quantity} of joint {joint} is not finite: {value}")]
    NotFinite {
        /// `position`, `velocity` or `acceleration`.
        quantity: &'static str,
        /// The joint index (0-based).
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// A magnet command is neither 0 nor 1.
    #[error("setpoint magnet command of end {end} is {value}, expected 0 or 1")]
    MagnetFlag {
        /// The arm end (0 or 1).
        end: usize,
        /// The offending byte.
        value: u8,
    },
    /// The brake command is neither 0 nor 1.
    #[error("setpoint brake command is {value}, expected 0 or 1")]
    BrakeFlag {
        /// The offending byte.
        value: u8,
    },
}

/// Why a [`Feedback`] is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FeedbackError {
    /// Sent by a peer of another protocol version.
    #[error("feedback has protocol version {found}, expected {expected}")]
    Version {
        /// The version in the payload.
        found: u32,
        /// Our version.
        expected: u32,
    },
    /// A measured position or velocity is NaN or infinite.
    #[error("feedback {quantity} of joint {joint} is not finite: {value}")]
    NotFinite {
        /// `position` or `velocity`.
        quantity: &'static str,
        /// The joint index (0-based).
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// A coil current is negative, NaN or infinite.
    #[error("feedback coil current of end {end} is {value} mA, expected a finite value >= 0")]
    CoilCurrent {
        /// The arm end (0 or 1).
        end: usize,
        /// The offending value (mA).
        value: f64,
    },
    /// A per-end flag is neither 0 nor 1.
    #[error("feedback flag `{flag}` of end {end} is {value}, expected 0 or 1")]
    Flag {
        /// `magnet_on`, `latched` or `latch_failed`.
        flag: &'static str,
        /// The arm end (0 or 1).
        end: usize,
        /// The offending byte.
        value: u8,
    },
    /// `brakes_engaged` or `estop_input` is neither 0 nor 1.
    #[error("feedback flag `{flag}` is {value}, expected 0 or 1")]
    SafetyFlag {
        /// `brakes_engaged` or `estop_input`.
        flag: &'static str,
        /// The offending byte.
        value: u8,
    },
    /// The verdict byte is not a known [`SetpointVerdict`](crate::SetpointVerdict).
    #[error("feedback verdict {value} is not a known verdict")]
    UnknownVerdict {
        /// The offending byte.
        value: u8,
    },
    /// The fault byte is not a known [`FaultCode`](crate::FaultCode).
    #[error("feedback fault code {value} is not a known fault")]
    UnknownFault {
        /// The offending byte.
        value: u8,
    },
    /// The drive reports cannot be read.
    #[error("feedback {0}")]
    Drives(#[from] crate::drives::DriveReportError),
}

/// Why a [`Command`] is malformed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// Sent by a peer of another protocol version.
    #[error("command has protocol version {found}, expected {expected}")]
    Version {
        /// The version in the payload.
        found: u32,
        /// Our version.
        expected: u32,
    },
    /// The kind byte is not a known [`CommandKind`].
    #[error("command kind {kind} is unknown")]
    UnknownKind {
        /// The offending byte.
        kind: u8,
    },
    /// The number of bases does not fit the kind (step: 1, walk: 1 to 16, stop and reset: 0).
    #[error("a {kind:?} command cannot carry {count} bases")]
    BaseCount {
        /// The command kind.
        kind: CommandKind,
        /// The number of bases it carries.
        count: u8,
    },
    /// A base name is empty.
    #[error("base name {index} of the command is empty")]
    EmptyBaseName {
        /// Index of the base in the command.
        index: usize,
    },
    /// A jog velocity is NaN or infinite.
    #[error("a jog velocity is not finite: {value}")]
    JogNotFinite { value: f64 },
    /// A joint jog names no joint 1 to 7.
    #[error("a joint jog names joint {joint}; joints are 1 to 7")]
    JogJoint { joint: u8 },
    /// A Cartesian jog's frame byte is no known frame.
    #[error("a Cartesian jog's frame code {frame} is unknown (0 world, 1 end)")]
    JogFrame { frame: u8 },
}

/// Why a [`CommandResponse`] or a [`Status`] is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// Sent by a peer of another protocol version.
    #[error("{payload} has protocol version {found}, expected {expected}")]
    Version {
        /// `command response` or `status`.
        payload: &'static str,
        /// The version in the payload.
        found: u32,
        /// Our version.
        expected: u32,
    },
    /// A phase, outcome, cause or fault byte that is no known code.
    #[error("{payload}: {source}")]
    Code {
        /// `command response` or `status`.
        payload: &'static str,
        /// Which enum, and the byte.
        #[source]
        source: crate::UnknownCode,
    },
    /// A joint position is NaN or infinite.
    #[error("status position of joint {joint} is not finite: {value}")]
    NotFinite {
        /// The joint index (0-based).
        joint: usize,
        /// The offending value.
        value: f64,
    },
}

fn first_non_finite(values: &[f64; JOINTS]) -> Option<(usize, f64)> {
    values
        .iter()
        .copied()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
}

fn first_non_flag(flags: &[u8; 2]) -> Option<(usize, u8)> {
    flags.iter().copied().enumerate().find(|(_, v)| *v > 1)
}

impl Setpoint {
    /// Checks the version, that every position, velocity and acceleration is finite, and
    /// that the magnet commands are 0 or 1. Real-time safe.
    pub fn validate(&self) -> Result<(), SetpointError> {
        if self.version != PROTOCOL_VERSION {
            return Err(SetpointError::Version {
                found: self.version,
                expected: PROTOCOL_VERSION,
            });
        }
        for (quantity, values) in [
            ("position", &self.q),
            ("velocity", &self.qd),
            ("acceleration", &self.qdd),
        ] {
            if let Some((joint, value)) = first_non_finite(values) {
                return Err(SetpointError::NotFinite {
                    quantity,
                    joint,
                    value,
                });
            }
        }
        if let Some((end, value)) = first_non_flag(&self.magnet_on) {
            return Err(SetpointError::MagnetFlag { end, value });
        }
        if self.brakes > 1 {
            return Err(SetpointError::BrakeFlag { value: self.brakes });
        }
        Ok(())
    }
}

impl Feedback {
    /// Checks the version, finite joints, 0/1 flags and a known verdict. Real-time safe.
    pub fn validate(&self) -> Result<(), FeedbackError> {
        if self.version != PROTOCOL_VERSION {
            return Err(FeedbackError::Version {
                found: self.version,
                expected: PROTOCOL_VERSION,
            });
        }
        for (quantity, values) in [("position", &self.q), ("velocity", &self.qd)] {
            if let Some((joint, value)) = first_non_finite(values) {
                return Err(FeedbackError::NotFinite {
                    quantity,
                    joint,
                    value,
                });
            }
        }
        for (flag, flags) in [
            ("magnet_on", &self.magnet_on),
            ("latched", &self.latched),
            ("latch_failed", &self.latch_failed),
        ] {
            if let Some((end, value)) = first_non_flag(flags) {
                return Err(FeedbackError::Flag { flag, end, value });
            }
        }
        for (flag, value) in [
            ("brakes_engaged", self.brakes_engaged),
            ("estop_input", self.estop_input),
        ] {
            if value > 1 {
                return Err(FeedbackError::SafetyFlag { flag, value });
            }
        }
        if self.verdict().is_err() {
            return Err(FeedbackError::UnknownVerdict {
                value: self.verdict,
            });
        }
        if self.fault().is_err() {
            return Err(FeedbackError::UnknownFault {
                value: self.fault_code,
            });
        }
        if let Some((joint, value)) = first_non_finite(&self.effort) {
            return Err(FeedbackError::NotFinite {
                quantity: "effort",
                joint,
                value,
            });
        }
        if let Some((end, &value)) = self
            .coil_current_ma
            .iter()
            .enumerate()
            .find(|(_, c)| !(c.is_finite() && **c >= 0.0))
        {
            return Err(FeedbackError::CoilCurrent { end, value });
        }
        self.drives.reports()?;
        Ok(())
    }
}

impl Command {
    /// Checks the version, a known kind, a base count that fits the kind and non-empty
    /// base names.
    pub fn validate(&self) -> Result<(), CommandError> {
        if self.version != PROTOCOL_VERSION {
            return Err(CommandError::Version {
                found: self.version,
                expected: PROTOCOL_VERSION,
            });
        }
        let kind = self
            .kind()
            .ok_or(CommandError::UnknownKind { kind: self.kind })?;
        let count = self.base_count as usize;
        let fits = match kind {
            CommandKind::Step => count == 1,
            CommandKind::Walk => (1..=MAX_WALK_BASES).contains(&count),
            CommandKind::Stop
            | CommandKind::Reset
            | CommandKind::EmergencyStop
            | CommandKind::EmergencyStopRelease
            | CommandKind::JogJoint
            | CommandKind::JogCartesian => count == 0,
        };
        if !fits {
            return Err(CommandError::BaseCount {
                kind,
                count: self.base_count,
            });
        }
        if let Some(index) = self.base_names().iter().position(|name| name.is_empty()) {
            return Err(CommandError::EmptyBaseName { index });
        }
        if let Some(value) = self.jog.velocity.iter().copied().find(|v| !v.is_finite()) {
            return Err(CommandError::JogNotFinite { value });
        }
        if kind == CommandKind::JogJoint && !(1..=JOINTS as u8).contains(&self.jog.joint) {
            return Err(CommandError::JogJoint {
                joint: self.jog.joint,
            });
        }
        if kind == CommandKind::JogCartesian
            && crate::JogFrameCode::try_from(self.jog.frame).is_err()
        {
            return Err(CommandError::JogFrame {
                frame: self.jog.frame,
            });
        }
        Ok(())
    }
}

impl CommandResponse {
    /// Checks the version and that the cause byte is a known code.
    pub fn validate(&self) -> Result<(), ReportError> {
        if self.version != PROTOCOL_VERSION {
            return Err(ReportError::Version {
                payload: "command response",
                found: self.version,
                expected: PROTOCOL_VERSION,
            });
        }
        self.cause().map_err(|source| ReportError::Code {
            payload: "command response",
            source,
        })?;
        Ok(())
    }
}

impl Status {
    /// Checks the version, that the phase, outcome, cause and fault bytes are known codes, and
    /// that the commanded and measured joints are finite.
    pub fn validate(&self) -> Result<(), ReportError> {
        if self.version != PROTOCOL_VERSION {
            return Err(ReportError::Version {
                payload: "status",
                found: self.version,
                expected: PROTOCOL_VERSION,
            });
        }
        self.phase().map_err(|source| ReportError::Code {
            payload: "status",
            source,
        })?;
        self.last_outcome().map_err(|source| ReportError::Code {
            payload: "status",
            source,
        })?;
        self.last_cause().map_err(|source| ReportError::Code {
            payload: "status",
            source,
        })?;
        self.fault().map_err(|source| ReportError::Code {
            payload: "status",
            source,
        })?;
        self.estop().map_err(|source| ReportError::Code {
            payload: "status",
            source,
        })?;
        self.estop_source().map_err(|source| ReportError::Code {
            payload: "status",
            source,
        })?;
        for health in &self.latch_health {
            health.hold_result().map_err(|source| ReportError::Code {
                payload: "status",
                source,
            })?;
        }
        for q in [&self.q, &self.q_measured] {
            if let Some((joint, value)) = first_non_finite(q) {
                return Err(ReportError::NotFinite { joint, value });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::payload::AbortCause;

    fn still_setpoint() -> Setpoint {
        Setpoint::new(
            1,
            0,
            [0.0; JOINTS],
            [0.0; JOINTS],
            [0.0; JOINTS],
            [true, false],
        )
    }

    #[test]
    fn a_finite_setpoint_is_valid() {
        assert_eq!(still_setpoint().validate(), Ok(()));
    }

    #[test]
    fn a_brake_command_is_0_or_1() {
        let mut setpoint = still_setpoint();
        setpoint.brakes = 1;
        assert_eq!(setpoint.validate(), Ok(()));
        setpoint.brakes = 2;
        assert_eq!(
            setpoint.validate(),
            Err(SetpointError::BrakeFlag { value: 2 })
        );
    }

    #[test]
    fn safety_flags_and_estop_codes_are_checked() {
        let mut fb = Feedback::empty();
        fb.estop_input = 3;
        assert_eq!(
            fb.validate(),
            Err(FeedbackError::SafetyFlag {
                flag: "estop_input",
                value: 3
            })
        );
        let mut status = Status::empty();
        assert_eq!(status.validate(), Ok(()));
        status.estop = 9;
        assert!(matches!(status.validate(), Err(ReportError::Code { .. })));
    }

    #[test]
    fn a_setpoint_with_nan_names_the_joint() {
        let mut setpoint = still_setpoint();
        setpoint.qd[4] = f64::NAN;
        match setpoint.validate() {
            Err(SetpointError::NotFinite {
                quantity: "velocity",
                joint: 4,
                value,
            }) => assert!(value.is_nan()),
            other => panic!("expected a NaN velocity in joint 4, got {other:?}"),
        }
    }

    #[test]
    fn a_setpoint_of_another_version_is_refused() {
        let mut setpoint = still_setpoint();
        setpoint.version = PROTOCOL_VERSION + 1;
        assert_eq!(
            setpoint.validate(),
            Err(SetpointError::Version {
                found: PROTOCOL_VERSION + 1,
                expected: PROTOCOL_VERSION
            })
        );
    }

    #[test]
    fn a_magnet_flag_other_than_zero_or_one_is_refused() {
        let mut setpoint = still_setpoint();
        setpoint.magnet_on[1] = 7;
        assert_eq!(
            setpoint.validate(),
            Err(SetpointError::MagnetFlag { end: 1, value: 7 })
        );
    }

    #[test]
    fn a_command_of_unknown_kind_is_malformed() {
        let mut command = Command::stop();
        command.kind = 42;
        assert_eq!(
            command.validate(),
            Err(CommandError::UnknownKind { kind: 42 })
        );
    }

    #[test]
    fn a_step_without_a_base_name_is_malformed() {
        assert_eq!(
            Command::step("").unwrap().validate(),
            Err(CommandError::EmptyBaseName { index: 0 })
        );
        assert_eq!(Command::step("base_2").unwrap().validate(), Ok(()));
    }

    #[test]
    fn a_status_with_an_infinite_joint_is_refused() {
        let status = Status {
            q: [0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0],
            ..Status::empty()
        };
        assert_eq!(
            status.validate(),
            Err(ReportError::NotFinite {
                joint: 2,
                value: f64::INFINITY
            })
        );
    }

    #[test]
    fn a_status_with_an_unknown_phase_outcome_cause_or_fault_byte_is_refused() {
        let unknown_cause = AbortCause::ALL.len() as u8;
        let cause_message = format!("status: abort cause code {unknown_cause} is unknown");
        for (field, message) in [
            (0, "status: phase code 11 is unknown"),
            (1, "status: outcome code 4 is unknown"),
            (2, "status: daemon fault code 6 is unknown"),
            (3, cause_message.as_str()),
        ] {
            let mut status = Status::empty();
            assert_eq!(status.validate(), Ok(()));
            match field {
                0 => status.phase = 11,
                1 => status.last_outcome = 4,
                2 => status.fault_code = 6,
                _ => status.last_cause = unknown_cause,
            }
            let refused = status.validate().unwrap_err();
            assert!(matches!(refused, ReportError::Code { .. }), "{refused:?}");
            assert_eq!(refused.to_string(), message);
        }
    }

    #[test]
    fn every_cause_survives_a_response_and_an_unknown_one_is_refused() {
        for &cause in AbortCause::ALL {
            let response = CommandResponse::rejected(cause, "why");
            assert_eq!(response.validate(), Ok(()));
            assert_eq!(response.cause(), Ok(cause));
        }
        let mut response = CommandResponse::accepted(7);
        assert_eq!(response.cause(), Ok(AbortCause::None));
        response.cause = 200;
        let refused = response.validate().unwrap_err();
        assert_eq!(
            refused.to_string(),
            "command response: abort cause code 200 is unknown"
        );
    }
}
