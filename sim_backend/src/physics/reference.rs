//! The motors' reference, as a drive's trajectory generator keeps it: a
//! written setpoint the reference can reach within the joints' velocity
//! limit by the next step, at a speed its own can change to within the
//! acceleration limit, is taken as written (a daemon's smooth stream passes
//! untouched); one further away or faster (after a stall, a hold, or a
//! reference that ran ahead of the arm) is approached from where the
//! reference is, within the velocity and acceleration limits, braking so as
//! not to overshoot it. The hardware stub's drives do the same with their
//! targets (by velocity only; a rigid-body arm needs the acceleration bound
//! too, since every motor saturating at once loads the support latch).
//! Written by hand: it is a few lines of arithmetic on our own limits.
use inchworm_kinematics::{JointLimits, JointVector, JOINTS};

/// Slack on the velocity limit before a setpoint counts as a jump: a
/// daemon's stream is planned at 80% of it, and its period jitters.
pub const VELOCITY_SLACK: f64 = 1.1;
/// Slack on the acceleration limit before a change of speed counts as a
/// jump: a stream planned at 80% of it, whose Cartesian moves take their
/// speeds from finite differences.
pub const ACCELERATION_SLACK: f64 = 2.0;
/// A reference further than this from the measured arm (rad) is out of the
/// arm's reach: an approach starts from the arm instead. Ten times the
/// motors' lag on a reference at 80% of the limits (2.4 mrad measured), so
/// that ordinary lag never re-bases an approach.
pub const FAR_FROM_THE_ARM_RAD: f64 = 0.025;

/// The reference the motors are framed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorReference {
    /// Position the motors pull to (rad).
    pub q: JointVector,
    /// Velocity feed-forward (rad/s).
    pub qd: JointVector,
}

impl MotorReference {
    /// At rest at `q`.
    pub fn at_rest(q: JointVector) -> MotorReference {
        MotorReference {
            q,
            qd: JointVector::zeros(),
        }
    }

    /// Take the setpoint (`q`, `qd`): as written when it is within reach
    /// over the next physics step of `dt` (s), else one limited step
    /// towards it. The step, not the time since the last setpoint: the
    /// motors pull to the reference from now on, whenever the last came. A
    /// joint whose setpoint is near the arm (`arm`: measured joints and
    /// speeds) and whose reference is not starts the approach from the arm.
    pub fn take(
        &mut self,
        setpoint: (&JointVector, &JointVector),
        limits: &[JointLimits; JOINTS],
        dt: f64,
        arm: impl FnOnce() -> (JointVector, JointVector),
    ) {
        let (q, qd) = setpoint;
        let mut arm = Some(arm);
        let mut measured: Option<(JointVector, JointVector)> = None;
        for j in 0..JOINTS {
            let v_max = limits[j].max_velocity * VELOCITY_SLACK;
            let a_max = limits[j].max_acceleration;
            let within_reach = |from_q: f64, from_qd: f64| {
                (q[j] - from_q).abs() <= v_max * dt
                    && (qd[j] - from_qd).abs() <= a_max * ACCELERATION_SLACK * dt
            };
            if within_reach(self.q[j], self.qd[j]) {
                self.q[j] = q[j];
                self.qd[j] = qd[j].clamp(-v_max, v_max);
                continue;
            }
            let (arm_q, arm_qd) = *measured.get_or_insert_with(|| match arm.take() {
                Some(read) => read(),
                None => (self.q, self.qd),
            });
            // A setpoint near the arm (a daemon's hold where the arm is) with a
            // reference far from it (run ahead of a lagging arm): from the arm.
            // A setpoint far from both (a stall, a load the motors cannot move)
            // is approached from the reference, so a lagging arm still shows.
            let near_the_arm = (q[j] - arm_q[j]).abs() <= FAR_FROM_THE_ARM_RAD;
            if near_the_arm && (self.q[j] - arm_q[j]).abs() > FAR_FROM_THE_ARM_RAD {
                self.q[j] = arm_q[j];
                self.qd[j] = arm_qd[j].clamp(-v_max, v_max);
                if within_reach(self.q[j], self.qd[j]) {
                    self.q[j] = q[j];
                    self.qd[j] = qd[j].clamp(-v_max, v_max);
                    continue;
                }
            }
            let gap = q[j] - self.q[j];
            // Fastest approach from which a_max still comes to the
            // setpoint's speed at the setpoint (a pursuit of a moving one),
            // within the limit itself: the slack is for a stream's jitter.
            let v_limit = limits[j].max_velocity;
            let wanted =
                (qd[j] + (2.0 * a_max * gap.abs()).sqrt().copysign(gap)).clamp(-v_limit, v_limit);
            let v = wanted.clamp(self.qd[j] - a_max * dt, self.qd[j] + a_max * dt);
            self.q[j] += v * dt;
            self.qd[j] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hold_where_the_arm_is_is_taken_from_the_arm_and_a_far_setpoint_from_the_reference() {
        let limits = limits();
        // The reference ran 0.5 rad ahead of an arm that lags at rest; a
        // setpoint further on is approached from the reference.
        let mut r = MotorReference::at_rest(JointVector::from_element(0.5));
        let arm = JointVector::zeros();
        r.take(
            (&JointVector::from_element(1.0), &JointVector::zeros()),
            &limits,
            1e-3,
            || (arm, JointVector::zeros()),
        );
        assert!(
            (r.q.amax() - 0.5).abs() < 0.01,
            "from the reference: {:?}",
            r.q
        );
        // Held where the arm is (a daemon's hold): taken at once.
        let mut r = MotorReference::at_rest(JointVector::from_element(0.5));
        r.take((&arm, &JointVector::zeros()), &limits, 1e-3, || {
            (arm, JointVector::zeros())
        });
        assert_eq!(r.q, arm);
    }

    fn limits() -> [JointLimits; JOINTS] {
        inchworm_kinematics::ArmModel::preset("default")
            .expect("default arm")
            .limits
    }

    #[test]
    fn a_reachable_setpoint_is_taken_as_written() {
        let mut r = MotorReference::at_rest(JointVector::zeros());
        r.qd = JointVector::from_element(0.799);
        let q = JointVector::from_element(0.0008);
        let qd = JointVector::from_element(0.8);
        r.take((&q, &qd), &limits(), 1e-3, || panic!("not read"));
        assert_eq!(r.q, q);
        assert_eq!(r.qd, qd);
    }

    #[test]
    fn a_far_setpoint_is_approached_within_the_limits_without_overshoot() {
        let limits = limits();
        let mut r = MotorReference::at_rest(JointVector::zeros());
        let far = JointVector::from_element(0.9);
        let mut previous = r;
        for _ in 0..5_000 {
            let at = r;
            r.take((&far, &JointVector::zeros()), &limits, 1e-3, || {
                (at.q, at.qd)
            });
            for j in 0..JOINTS {
                assert!(r.qd[j].abs() <= limits[j].max_velocity * VELOCITY_SLACK + 1e-12);
                assert!(r.q[j] <= far[j] + 1e-3, "no overshoot beyond one step");
                let a = (r.qd[j] - previous.qd[j]).abs() / 1e-3;
                let bound = limits[j].max_acceleration * ACCELERATION_SLACK;
                assert!(a <= bound + 1e-9, "joint {j}: {a} rad/s^2");
            }
            previous = r;
        }
        assert_eq!(r.q, far, "reached in the end");
    }
}
