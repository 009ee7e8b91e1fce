//! The checks every backend applies to a setpoint before acting on it.
use inchworm_kinematics::JointLimits;
use inchworm_protocol::{Setpoint, SetpointError, SetpointVerdict, JOINTS};

/// Slack on the position limits (radians), so that a setpoint computed to
/// sit exactly on a limit is not refused for a rounding error.
pub const LIMIT_SLACK_RAD: f64 = 1e-9;

/// The verdict a backend gives `setpoint` before applying it, in this order:
/// the protocol's own check ([`Setpoint::validate`]: version, finite values,
/// magnet commands 0 or 1); any position outside its joint limits (with
/// [`LIMIT_SLACK_RAD`]). Velocity limits are not a reason to refuse: a
/// backend enforces them by limiting the motion it makes.
pub fn validate_setpoint(setpoint: &Setpoint, limits: &[JointLimits; JOINTS]) -> SetpointVerdict {
    match setpoint.validate() {
        Ok(()) => {}
        Err(SetpointError::Version { .. }) => return SetpointVerdict::RejectedVersion,
        Err(SetpointError::NotFinite { .. }) => return SetpointVerdict::RejectedNotFinite,
        Err(SetpointError::MagnetFlag { .. }) => return SetpointVerdict::RejectedMalformed,
    }
    let inside = setpoint
        .q
        .iter()
        .zip(limits.iter())
        .all(|(q, l)| *q >= l.min - LIMIT_SLACK_RAD && *q <= l.max + LIMIT_SLACK_RAD);
    if !inside {
        return SetpointVerdict::RejectedOutsideLimits;
    }
    SetpointVerdict::Applied
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_magnet_command_other_than_zero_or_one_is_refused_as_malformed() {
        // Found by the setpoint fuzz target: 154 was applied as "on".
        let mut sp = Setpoint::new(
            1,
            0,
            [0.0; JOINTS],
            [0.0; JOINTS],
            [0.0; JOINTS],
            [false; 2],
        );
        sp.magnet_on[0] = 154;
        assert_eq!(
            validate_setpoint(&sp, &limits()),
            SetpointVerdict::RejectedMalformed
        );
    }

    fn limits() -> [JointLimits; JOINTS] {
        [JointLimits {
            min: -1.0,
            max: 1.0,
            max_velocity: 1.0,
            max_acceleration: 1.0,
        }; JOINTS]
    }

    fn setpoint(q: [f64; JOINTS]) -> Setpoint {
        Setpoint::new(1, 0, q, [0.0; JOINTS], [0.0; JOINTS], [true, false])
    }

    #[test]
    fn a_setpoint_inside_limits_is_applied() {
        assert_eq!(
            validate_setpoint(&setpoint([0.5; JOINTS]), &limits()),
            SetpointVerdict::Applied
        );
    }

    #[test]
    fn a_setpoint_exactly_on_a_limit_is_applied() {
        assert_eq!(
            validate_setpoint(&setpoint([1.0; JOINTS]), &limits()),
            SetpointVerdict::Applied
        );
    }

    #[test]
    fn a_nan_velocity_is_refused_as_not_finite() {
        let mut s = setpoint([0.0; JOINTS]);
        s.qd[3] = f64::NAN;
        assert_eq!(
            validate_setpoint(&s, &limits()),
            SetpointVerdict::RejectedNotFinite
        );
    }

    #[test]
    fn an_infinite_position_is_refused_as_not_finite() {
        let mut q = [0.0; JOINTS];
        q[6] = f64::INFINITY;
        assert_eq!(
            validate_setpoint(&setpoint(q), &limits()),
            SetpointVerdict::RejectedNotFinite
        );
    }

    #[test]
    fn a_position_past_a_limit_is_refused() {
        let mut q = [0.0; JOINTS];
        q[2] = -1.01;
        assert_eq!(
            validate_setpoint(&setpoint(q), &limits()),
            SetpointVerdict::RejectedOutsideLimits
        );
    }

    #[test]
    fn a_wrong_version_is_refused_before_anything_else() {
        let mut s = setpoint([f64::NAN; JOINTS]);
        s.version = inchworm_protocol::PROTOCOL_VERSION + 1;
        assert_eq!(
            validate_setpoint(&s, &limits()),
            SetpointVerdict::RejectedVersion
        );
    }
}
