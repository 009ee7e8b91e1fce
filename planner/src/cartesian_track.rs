//! Following a Cartesian path (line + slerp) by solving IK on every tick,
//! along a time scaling made for it: the planner samples the joint path,
//! bounds the path speed and acceleration where the Jacobian needs it so that
//! every joint stays within its limits, then rehearses the track tick by tick
//! with the very `advance` the loop runs. A track it returns is one the loop
//! can follow at the same nominal times.
use inchworm_kinematics::{
    solve_nearest, CartesianLine, Chain, IkError, JointLimits, JointVector, LockedJoint,
    PathTiming, TimingError, JOINTS, TIMING_INTERVALS, TIMING_KNOTS,
};
use thiserror::Error;

/// IK samples per timing interval when the joint path is measured.
const SAMPLES_PER_INTERVAL: usize = 4;
/// Retimings tried, each with half the joint-limit fraction of the one before.
const RETIMINGS: usize = 3;

/// Progress along one timed Cartesian path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianTrack {
    pub line: CartesianLine,
    pub timing: PathTiming,
    pub lock: LockedJoint,
    /// Trajectory time into the track (s).
    pub t: f64,
}

/// Bounds a Cartesian move is timed within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLimits {
    /// Peak linear speed and acceleration of the end (m/s, m/s²).
    pub speed: f64,
    pub acceleration: f64,
    /// Peak angular speed and acceleration of the end (rad/s, rad/s²).
    pub angular_speed: f64,
    pub angular_acceleration: f64,
    /// Fraction of each joint's velocity and acceleration limit the timing may use.
    pub joint_fraction: f64,
    /// Longest move accepted (s): a longer one is crawling past a singularity.
    pub max_duration: f64,
}

/// Why a Cartesian move cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TrackError {
    #[error("no inverse kinematics at {s:.2} of the path: {error}")]
    Unreachable { s: f64, error: IkError },
    #[error("a singularity on the path: {0}")]
    Stalled(TimingError),
    #[error("within the joint limits it takes {duration:.1} s, more than {max:.1} s (close to a singularity)")]
    TooSlow { duration: f64, max: f64 },
    #[error("at t = {t:.3} s: {error}")]
    Rehearsal { t: f64, error: IkError },
    #[error("at t = {t:.3} s joint {joint} accelerates at {acceleration:.2} rad/s², limit {limit:.2} rad/s²")]
    Acceleration {
        t: f64,
        joint: usize,
        acceleration: f64,
        limit: f64,
    },
}

impl CartesianTrack {
    pub fn duration(&self) -> f64 {
        self.timing.duration()
    }

    pub fn finished(&self) -> bool {
        self.t >= self.duration()
    }

    pub fn progress(&self) -> f64 {
        let d = self.duration();
        if d <= 0.0 {
            1.0
        } else {
            (self.t / d).clamp(0.0, 1.0)
        }
    }

    /// The same path and lock backwards, from the start of its clock.
    pub fn reversed(&self) -> CartesianTrack {
        CartesianTrack {
            line: self.line.reversed(),
            timing: self.timing.reversed(),
            lock: self.lock,
            t: 0.0,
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
        self.t = (self.t + dt_trajectory).min(self.duration());
        let [s, _, _] = self.timing.eval(self.t);
        solve_nearest(
            chain,
            limits,
            &self.line.pose_at(s),
            self.lock,
            previous,
            dt_tick,
        )
    }

    /// Times `line` for the arm starting at `start` (whose tip is at
    /// `line.start`) with `lock`, and rehearses it at one tick per `dt`.
    /// Returns the track and the joints at its end.
    pub fn plan(
        line: CartesianLine,
        lock: LockedJoint,
        chain: &Chain,
        limits: &[JointLimits; JOINTS],
        start: &JointVector,
        bounds: &PathLimits,
        dt: f64,
    ) -> Result<(CartesianTrack, JointVector), TrackError> {
        let path = sample_joint_path(&line, lock, chain, limits, start)?;
        let mut fraction = bounds.joint_fraction;
        let mut failure = None;
        for _ in 0..RETIMINGS {
            let timing = time_path(&line, &path, limits, bounds, fraction)?;
            if timing.duration() > bounds.max_duration {
                return Err(TrackError::TooSlow {
                    duration: timing.duration(),
                    max: bounds.max_duration,
                });
            }
            let track = CartesianTrack {
                line,
                timing,
                lock,
                t: 0.0,
            };
            match track.rehearse(chain, limits, start, dt) {
                Ok(end) => return Ok((track, end)),
                Err(e) => failure = Some(e),
            }
            fraction *= 0.5;
        }
        Err(failure.expect("at least one timing was rehearsed"))
    }

    /// The joints on every tick of the track from `start`, as the loop will
    /// command them (planning side: allocates). Stops at the first tick IK
    /// refuses, which a rehearsed track has none of.
    pub fn joint_path(
        &self,
        chain: &Chain,
        limits: &[JointLimits; JOINTS],
        start: &JointVector,
        dt: f64,
    ) -> Vec<JointVector> {
        let mut track = *self;
        track.t = 0.0;
        let mut path = vec![*start];
        while !track.finished() {
            match track.advance(chain, limits, path.last().expect("never empty"), dt, dt) {
                Ok(q) => path.push(q),
                Err(_) => break,
            }
        }
        path
    }

    /// Runs the whole track at one tick per `dt` from `start`, checking every
    /// joint's velocity (in `advance`) and its acceleration by the same finite
    /// differences the step machine commands; returns the final joints.
    pub fn rehearse(
        mut self,
        chain: &Chain,
        limits: &[JointLimits; JOINTS],
        start: &JointVector,
        dt: f64,
    ) -> Result<JointVector, TrackError> {
        let mut q = *start;
        let mut qd = JointVector::zeros();
        while !self.finished() {
            let next = self
                .advance(chain, limits, &q, dt, dt)
                .map_err(|error| TrackError::Rehearsal { t: self.t, error })?;
            let next_qd = (next - q) / dt;
            for (j, limit) in limits.iter().enumerate() {
                let acceleration = (next_qd[j] - qd[j]) / dt;
                if acceleration.abs() > limit.max_acceleration {
                    return Err(TrackError::Acceleration {
                        t: self.t,
                        joint: j + 1,
                        acceleration,
                        limit: limit.max_acceleration,
                    });
                }
            }
            q = next;
            qd = next_qd;
        }
        Ok(q)
    }
}

const SAMPLES: usize = TIMING_INTERVALS * SAMPLES_PER_INTERVAL;

/// Joints at `SAMPLES + 1` evenly spaced path parameters, each the branch
/// nearest to the one before, starting at `start`.
fn sample_joint_path(
    line: &CartesianLine,
    lock: LockedJoint,
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    start: &JointVector,
) -> Result<[JointVector; SAMPLES + 1], TrackError> {
    let mut path = [*start; SAMPLES + 1];
    for i in 1..=SAMPLES {
        let s = i as f64 / SAMPLES as f64;
        path[i] = solve_nearest(
            chain,
            limits,
            &line.pose_at(s),
            lock,
            &path[i - 1],
            f64::MAX,
        )
        .map_err(|error| TrackError::Unreachable { s, error })?;
    }
    Ok(path)
}

/// The fastest timing of `line` under the Cartesian bounds and, per interval,
/// the joint bounds: |q'| ds/dt within `fraction` of the velocity limit and
/// |q' d2s/dt2 + q'' (ds/dt)^2| within `fraction` of the acceleration limit,
/// half of it for each term. q' and q'' are finite differences of `path`.
fn time_path(
    line: &CartesianLine,
    path: &[JointVector; SAMPLES + 1],
    limits: &[JointLimits; JOINTS],
    bounds: &PathLimits,
    fraction: f64,
) -> Result<PathTiming, TrackError> {
    let h = 1.0 / SAMPLES as f64;
    let (length, angle) = (line.length(), line.angle());
    let cap = |distance: f64, limit: f64| {
        if distance > 0.0 {
            limit / distance
        } else {
            f64::INFINITY
        }
    };
    let speed_cap = cap(length, bounds.speed).min(cap(angle, bounds.angular_speed));
    let acceleration_cap =
        cap(length, bounds.acceleration).min(cap(angle, bounds.angular_acceleration));

    let mut interval_speed = [speed_cap; TIMING_INTERVALS];
    let mut acceleration = [acceleration_cap; TIMING_INTERVALS];
    for k in 0..TIMING_INTERVALS {
        let first = k * SAMPLES_PER_INTERVAL;
        let mut d1 = JointVector::zeros();
        let mut d2 = JointVector::zeros();
        for i in first..first + SAMPLES_PER_INTERVAL {
            let slope = (path[i + 1] - path[i]) / h;
            d1 = d1.zip_map(&slope, |m, v| m.max(v.abs()));
            let centre = i.clamp(1, SAMPLES - 1);
            let curvature = (path[centre + 1] - 2.0 * path[centre] + path[centre - 1]) / (h * h);
            d2 = d2.zip_map(&curvature, |m, v| m.max(v.abs()));
        }
        for (j, limit) in limits.iter().enumerate() {
            let v = fraction * limit.max_velocity;
            let a = fraction * limit.max_acceleration;
            if d1[j] > 0.0 {
                interval_speed[k] = interval_speed[k].min(v / d1[j]);
                acceleration[k] = acceleration[k].min(0.5 * a / d1[j]);
            }
            if d2[j] > 0.0 {
                interval_speed[k] = interval_speed[k].min((0.5 * a / d2[j]).sqrt());
            }
        }
    }
    let mut speed = [f64::INFINITY; TIMING_KNOTS];
    for k in 0..TIMING_KNOTS {
        let before = if k > 0 {
            interval_speed[k - 1]
        } else {
            f64::INFINITY
        };
        let after = interval_speed.get(k).copied().unwrap_or(f64::INFINITY);
        speed[k] = before.min(after);
    }
    PathTiming::fastest(&speed, &acceleration).map_err(TrackError::Stalled)
}
