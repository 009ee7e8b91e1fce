//! Following a Cartesian segment by solving IK on every tick. The planner
//! runs the very same code ahead of time, so a goal it accepts is one the
//! loop can follow.
use inchworm_kinematics::{
    solve_nearest, CartesianQuintic, Chain, IkError, JointLimits, JointVector, LockedJoint, JOINTS,
};

/// Progress along one Cartesian segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianTrack {
    pub segment: CartesianQuintic,
    pub lock: LockedJoint,
    /// Trajectory time into the segment (s).
    pub t: f64,
}

impl CartesianTrack {
    pub fn new(segment: CartesianQuintic, lock: LockedJoint) -> CartesianTrack {
        CartesianTrack {
            segment,
            lock,
            t: 0.0,
        }
    }

    pub fn finished(&self) -> bool {
        self.t >= self.segment.duration()
    }

    pub fn progress(&self) -> f64 {
        let d = self.segment.duration();
        if d <= 0.0 {
            1.0
        } else {
            (self.t / d).clamp(0.0, 1.0)
        }
    }

    /// Advances the trajectory clock by `dt_trajectory` and solves the pose
    /// there, nearest to `previous`, each joint within its velocity limit over
    /// one tick of `dt_tick`. No allocation.
    pub fn advance(
        &mut self,
        chain: &Chain,
        limits: &[JointLimits; JOINTS],
        previous: &JointVector,
        dt_trajectory: f64,
        dt_tick: f64,
    ) -> Result<JointVector, IkError> {
        self.t = (self.t + dt_trajectory).min(self.segment.duration());
        let pose = self.segment.eval(self.t);
        solve_nearest(chain, limits, &pose, self.lock, previous, dt_tick)
    }

    /// Runs the whole segment at one tick per `dt` from `start`; returns the final joints.
    pub fn rehearse(
        mut self,
        chain: &Chain,
        limits: &[JointLimits; JOINTS],
        start: &JointVector,
        dt: f64,
    ) -> Result<JointVector, RehearsalFailure> {
        let mut q = *start;
        while !self.finished() {
            q = self
                .advance(chain, limits, &q, dt, dt)
                .map_err(|error| RehearsalFailure { t: self.t, error })?;
        }
        Ok(q)
    }
}

/// Where a rehearsed segment could not be followed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RehearsalFailure {
    pub t: f64,
    pub error: IkError,
}
