//! What a backend is told to do: typed joint and magnet commands, decoded
//! from the wire [`Setpoint`] in one place ([`decode_setpoint`]) after the
//! protocol's own validator has passed it.
use inchworm_kinematics::{ArmEnd, JointLimits, JointVector, JOINTS};
use inchworm_protocol::{Setpoint, SetpointError, SetpointVerdict};

/// Slack on the position limits (radians), so that a setpoint computed to
/// sit exactly on a limit is not refused for a rounding error.
pub const LIMIT_SLACK_RAD: f64 = 1e-9;

/// The reference for the joints: position, velocity and acceleration per
/// joint, model numbering. All finite and, for positions, inside the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCommand {
    /// Positions (rad).
    pub q: JointVector,
    /// Velocities (rad/s), the feed-forward of the reference.
    pub qd: JointVector,
    /// Accelerations (rad/s^2), the feed-forward of the reference.
    pub qdd: JointVector,
}

impl JointCommand {
    /// Stand still at `q`.
    pub fn hold_at(q: JointVector) -> JointCommand {
        JointCommand {
            q,
            qd: JointVector::zeros(),
            qdd: JointVector::zeros(),
        }
    }
}

/// What each end's electromagnet is told: energised or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MagnetCommand {
    /// Per end, index 0 = end 0: `true` = energise.
    pub on: [bool; 2],
}

impl MagnetCommand {
    /// The command for one end.
    pub fn is_on(&self, end: ArmEnd) -> bool {
        self.on[end.index()]
    }
}

/// One applied command: what [`crate::Backend::write`] receives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackendCommand {
    /// The joint reference.
    pub joints: JointCommand,
    /// The magnets.
    pub magnets: MagnetCommand,
    /// Engage every joint's holding brake (the daemon's emergency stop, once at rest):
    /// the joints then hold where they are, whatever the joint reference says.
    pub brakes: bool,
}

/// Why a setpoint was refused (the arm then holds).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SetpointRefusal {
    /// The protocol's validator refused the wire payload.
    #[error(transparent)]
    Wire(#[from] SetpointError),
    /// A position is outside its joint limits.
    #[error(
        "setpoint position of joint {joint} is {value} rad, outside its limits {min}..{max} rad"
    )]
    OutsideLimits {
        /// The joint index (0-based).
        joint: usize,
        /// The offending value.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// Meant for another incarnation of this backend: the daemon planned it for the arm
    /// as an earlier backend reported it and has not yet resynchronised to this one.
    #[error("setpoint meant for backend incarnation {aimed_at:016x}; this one is {ours:016x}")]
    Stale {
        /// The incarnation the setpoint names.
        aimed_at: u64,
        /// This backend's incarnation.
        ours: u64,
    },
}

impl SetpointRefusal {
    /// The verdict the feedback carries for this refusal.
    pub fn verdict(&self) -> SetpointVerdict {
        match self {
            SetpointRefusal::Wire(SetpointError::Version { .. }) => {
                SetpointVerdict::RejectedVersion
            }
            SetpointRefusal::Wire(SetpointError::NotFinite { .. }) => {
                SetpointVerdict::RejectedNotFinite
            }
            SetpointRefusal::Wire(
                SetpointError::MagnetFlag { .. } | SetpointError::BrakeFlag { .. },
            ) => SetpointVerdict::RejectedMalformed,
            SetpointRefusal::OutsideLimits { .. } => SetpointVerdict::RejectedOutsideLimits,
            SetpointRefusal::Stale { .. } => SetpointVerdict::RejectedStale,
        }
    }
}

/// The one decoding of a wire setpoint: [`Setpoint::validate`] (version,
/// finite numbers, magnet flags of 0 or 1), then every position inside its
/// limits (with [`LIMIT_SLACK_RAD`]). Velocity limits are not a reason to
/// refuse: a backend enforces them by the motion it makes. A setpoint that names
/// another backend incarnation than `incarnation` is refused as stale (either
/// side 0: not stated, not checked). Real-time safe.
pub fn decode_setpoint(
    setpoint: &Setpoint,
    limits: &[JointLimits; JOINTS],
    incarnation: u64,
) -> Result<BackendCommand, SetpointRefusal> {
    setpoint.validate()?;
    let aimed_at = setpoint.backend_incarnation;
    if aimed_at != 0 && incarnation != 0 && aimed_at != incarnation {
        return Err(SetpointRefusal::Stale {
            aimed_at,
            ours: incarnation,
        });
    }
    for (joint, (value, l)) in setpoint.q.iter().zip(limits.iter()).enumerate() {
        if *value < l.min - LIMIT_SLACK_RAD || *value > l.max + LIMIT_SLACK_RAD {
            return Err(SetpointRefusal::OutsideLimits {
                joint,
                value: *value,
                min: l.min,
                max: l.max,
            });
        }
    }
    Ok(BackendCommand {
        joints: JointCommand {
            q: JointVector::from(setpoint.q),
            qd: JointVector::from(setpoint.qd),
            qdd: JointVector::from(setpoint.qdd),
        },
        magnets: MagnetCommand {
            on: [setpoint.magnet(0), setpoint.magnet(1)],
        },
        brakes: setpoint.brakes_engaged(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_protocol::PROTOCOL_VERSION;

    fn limits() -> [JointLimits; JOINTS] {
        [JointLimits {
            min: -1.0,
            max: 1.0,
            max_velocity: 1.0,
            max_acceleration: 1.0,
        }; JOINTS]
    }

    fn setpoint(q: [f64; JOINTS]) -> Setpoint {
        Setpoint::new(1, 0, q, [0.1; JOINTS], [0.2; JOINTS], [true, false])
    }

    fn verdict(s: &Setpoint) -> SetpointVerdict {
        match decode_setpoint(s, &limits(), 0) {
            Ok(_) => SetpointVerdict::Applied,
            Err(refusal) => refusal.verdict(),
        }
    }

    #[test]
    fn a_setpoint_inside_limits_decodes_to_the_same_numbers_and_magnets() {
        let command = decode_setpoint(&setpoint([0.5; JOINTS]), &limits(), 0).expect("valid");
        assert_eq!(command.joints.q, JointVector::repeat(0.5));
        assert_eq!(command.joints.qd, JointVector::repeat(0.1));
        assert_eq!(command.joints.qdd, JointVector::repeat(0.2));
        assert_eq!(command.magnets.on, [true, false]);
    }

    #[test]
    fn a_setpoint_exactly_on_a_limit_is_applied() {
        assert_eq!(verdict(&setpoint([1.0; JOINTS])), SetpointVerdict::Applied);
    }

    #[test]
    fn a_position_past_a_limit_is_refused_naming_the_joint() {
        let mut q = [0.0; JOINTS];
        q[2] = -1.01;
        assert_eq!(
            decode_setpoint(&setpoint(q), &limits(), 0),
            Err(SetpointRefusal::OutsideLimits {
                joint: 2,
                value: -1.01,
                min: -1.0,
                max: 1.0
            })
        );
        assert_eq!(
            verdict(&setpoint(q)),
            SetpointVerdict::RejectedOutsideLimits
        );
    }

    #[test]
    fn a_setpoint_for_another_backend_incarnation_is_stale() {
        let mut s = setpoint([0.5; JOINTS]);
        s.backend_incarnation = 7;
        assert_eq!(
            decode_setpoint(&s, &limits(), 9),
            Err(SetpointRefusal::Stale {
                aimed_at: 7,
                ours: 9
            })
        );
        assert_eq!(
            SetpointRefusal::Stale {
                aimed_at: 7,
                ours: 9
            }
            .verdict(),
            SetpointVerdict::RejectedStale
        );
        // Named right, or not stated on either side: decoded.
        assert!(decode_setpoint(&s, &limits(), 7).is_ok());
        assert!(decode_setpoint(&s, &limits(), 0).is_ok());
        s.backend_incarnation = 0;
        assert!(decode_setpoint(&s, &limits(), 9).is_ok());
    }

    #[test]
    fn a_nan_velocity_is_refused_as_not_finite() {
        let mut s = setpoint([0.0; JOINTS]);
        s.qd[3] = f64::NAN;
        assert_eq!(verdict(&s), SetpointVerdict::RejectedNotFinite);
    }

    #[test]
    fn a_magnet_byte_of_seven_is_malformed_not_on() {
        let mut s = setpoint([0.0; JOINTS]);
        s.magnet_on[1] = 7;
        assert_eq!(verdict(&s), SetpointVerdict::RejectedMalformed);
    }

    #[test]
    fn a_wrong_version_is_refused_before_anything_else() {
        let mut s = setpoint([f64::NAN; JOINTS]);
        s.version = PROTOCOL_VERSION + 1;
        assert_eq!(verdict(&s), SetpointVerdict::RejectedVersion);
    }
}
