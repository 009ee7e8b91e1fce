//! Jogging, as the loop runs it: one joint at a speed, or the free end at a linear
//! and angular velocity (in the world frame or the end's own), while jog commands
//! keep arriving. Each command is good for [`DEADMAN_NS`] (200 ms, a teach pendant's
//! deadman): when none follows, the arm decelerates to a hold.
//!
//! Every tick:
//! - the commanded joint velocity goes towards the wanted one within
//!   [`JOG_ACCELERATION_SHARE`] of each joint's acceleration limit; the wanted one is
//!   capped at [`JOG_SPEED_SHARE`] of each velocity limit (a Cartesian jog at
//!   [`JOG_LINEAR_M_S`] and [`JOG_ANGULAR_RAD_S`] first, then resolved through the
//!   damped least-squares inverse of the support chain's Jacobian, scaled down as a
//!   whole so that no joint exceeds its cap: the direction is kept);
//! - where the arm would come to rest if it decelerated from there (each joint at its
//!   jog acceleration) is checked against the joint limits and the planner's collision
//!   check (the sphere check with the planner's clearance margin, rooted at the
//!   support end): if either fails, the jog stops, decelerating, and says which joint,
//!   or which link and which solid (or link): the arm stops short of the margin;
//! - the setpoint is the integrated position, velocity and acceleration.
//!
//! Jogging never touches a magnet, runs only with no goal, one end latched (the armd
//! command thread refuses it in double support and the loop checks the stance again),
//! and allocates nothing (the check is built by the command thread and handed over).
use inchworm_kinematics::ik_numeric::jacobian;
use inchworm_kinematics::{Chain, JointLimits, JointState, JointVector, World, JOINTS};
use inchworm_planner::clearance::{Contact, SphereCheck};
use inchworm_planner::stance::Stance;
use nalgebra::{Matrix6, Vector3, Vector6};

/// How long one jog command is good for (ns).
pub const DEADMAN_NS: u64 = 200_000_000;
/// A jog's speed cap, as a share of each joint's velocity limit.
pub const JOG_SPEED_SHARE: f64 = 0.25;
/// A jog's acceleration, as a share of each joint's acceleration limit.
pub const JOG_ACCELERATION_SHARE: f64 = 0.5;
/// A Cartesian jog's linear speed cap (m/s).
pub const JOG_LINEAR_M_S: f64 = 0.05;
/// A Cartesian jog's angular speed cap (rad/s).
pub const JOG_ANGULAR_RAD_S: f64 = 0.2;
/// Damping of the least-squares inverse (m, rad): near a singularity the jog slows
/// instead of turning a joint fast.
const DLS_DAMPING: f64 = 0.02;
/// How far inside a joint limit a jog stops (rad).
const LIMIT_SLACK_RAD: f64 = 1e-3;
/// A speed below this is at rest (rad/s).
const AT_REST: f64 = 1e-9;

/// The frame a Cartesian jog's velocities are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JogFrame {
    /// The station's frame.
    World,
    /// The free end's own frame (its magnet face).
    End,
}

/// What a jog command asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JogKind {
    /// Joint `joint` (0-based) at `speed` (rad/s, capped).
    Joint { joint: usize, speed: f64 },
    /// The free end at `linear` (m/s) and `angular` (rad/s) in `frame`.
    Cartesian {
        linear: [f64; 3],
        angular: [f64; 3],
        frame: JogFrame,
    },
}

/// One jog command on its way to the loop.
#[derive(Debug)]
pub struct JogOrder {
    pub kind: JogKind,
    /// The client's CLOCK_MONOTONIC stamp (for the key-to-motion latency; 0: none).
    pub sent_ns: u64,
    /// The stance the command thread accepted it in.
    pub stance: Stance,
    /// The collision check for that stance, when it is new to the loop.
    pub check: Option<Box<SphereCheck>>,
}

/// Why a jog stopped before its commands did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JogStop {
    /// The joint (0-based) would pass its limit.
    JointLimit { joint: usize },
    /// A link would come within the margin of an obstacle.
    Contact(Contact),
    /// The arm no longer stands as the command was given (a goal, a fault, a stop).
    StanceChanged,
    /// No collision check for the stance (not yet handed over).
    NoCheck,
    /// A fault or a lost backend: the jog decelerates to a hold.
    Halted,
}

/// The loop's jog.
pub struct Jogger {
    chains: [Chain; 2],
    limits: [JointLimits; JOINTS],
    cap: [f64; JOINTS],
    acceleration: [f64; JOINTS],
    check: Option<(Stance, Box<SphereCheck>)>,
    kind: Option<JogKind>,
    stance: Option<Stance>,
    /// Rotation of the support chain's base in the world.
    root_rotation: nalgebra::UnitQuaternion<f64>,
    deadline_ns: u64,
    v: JointVector,
    active: bool,
    stopped: Option<JogStop>,
    /// The client stamp of the command that set the arm moving from rest, until it moves.
    awaiting: Option<u64>,
    /// The newest (client stamp, loop time of the first tick that moved).
    latency: (u64, u64),
    commands: u64,
}

impl Jogger {
    pub fn new(model: &inchworm_kinematics::ArmModel) -> Jogger {
        Jogger {
            chains: [
                Chain::new(model, inchworm_kinematics::ArmEnd::End0),
                Chain::new(model, inchworm_kinematics::ArmEnd::End1),
            ],
            limits: model.limits,
            cap: model.limits.map(|l| JOG_SPEED_SHARE * l.max_velocity),
            acceleration: model
                .limits
                .map(|l| JOG_ACCELERATION_SHARE * l.max_acceleration),
            check: None,
            kind: None,
            stance: None,
            root_rotation: nalgebra::UnitQuaternion::identity(),
            deadline_ns: 0,
            v: JointVector::zeros(),
            active: false,
            stopped: None,
            awaiting: None,
            latency: (0, 0),
            commands: 0,
        }
    }

    /// A jog runs (moving or decelerating to its hold).
    pub fn active(&self) -> bool {
        self.active
    }
    /// Why the newest jog stopped before its commands did (`None`: it did not).
    pub fn stopped(&self) -> Option<JogStop> {
        self.stopped
    }
    /// The newest key-to-motion pair: the client's stamp of the command that set the arm
    /// moving, and the loop's time of the first tick that moved it (0, 0: none yet).
    pub fn latency(&self) -> (u64, u64) {
        self.latency
    }
    /// Jog commands taken.
    pub fn commands(&self) -> u64 {
        self.commands
    }

    /// Takes a jog command at `now_ns`; returns the collision check it replaces (for
    /// the command thread to drop: the loop frees nothing).
    pub fn take(
        &mut self,
        mut order: JogOrder,
        now_ns: u64,
        world: &World,
    ) -> Option<Box<SphereCheck>> {
        let spent = order
            .check
            .take()
            .and_then(|c| self.check.replace((order.stance, c)))
            .map(|(_, c)| c);
        self.commands += 1;
        if self.stance != Some(order.stance) || !self.active {
            self.root_rotation = order.stance.root_in_world(world).rotation;
        }
        if !self.active || self.v.amax() <= AT_REST {
            self.awaiting = Some(order.sent_ns);
        }
        self.kind = Some(order.kind);
        self.stance = Some(order.stance);
        self.deadline_ns = now_ns.saturating_add(DEADMAN_NS);
        self.active = true;
        self.stopped = None;
        spent
    }

    /// Ends the jog where it is (the loop takes the arm over: an emergency stop, a goal).
    pub fn cancel(&mut self) {
        self.active = false;
        self.kind = None;
        self.v = JointVector::zeros();
        self.awaiting = None;
    }

    /// Stops a running jog, decelerating (a fault, a lost backend).
    pub fn halt(&mut self) {
        if self.active {
            self.stopped.get_or_insert(JogStop::Halted);
        }
    }

    /// One tick at `now_ns` from the setpoint `from`, the arm standing in `stance`: the
    /// jog's setpoint, or `None` when no jog runs.
    pub fn tick(
        &mut self,
        now_ns: u64,
        from: &JointState,
        stance: &Stance,
        dt: f64,
    ) -> Option<JointState> {
        if !self.active {
            return None;
        }
        if self.stance != Some(*stance) {
            self.stopped.get_or_insert(JogStop::StanceChanged);
        }
        let check_ready = self
            .check
            .as_ref()
            .is_some_and(|(s, _)| Some(*s) == self.stance);
        if !check_ready {
            self.stopped.get_or_insert(JogStop::NoCheck);
        }
        let wanted = match (self.kind, self.stopped) {
            (Some(kind), None) if now_ns < self.deadline_ns => self.wanted(kind, stance, &from.q),
            _ => JointVector::zeros(),
        };
        let before = self.v;
        let mut v = self.accelerate(&before, &wanted, dt);
        if let Some(stop) = self.blocked(&from.q, &v, dt) {
            self.stopped.get_or_insert(stop);
            v = self.accelerate(&before, &JointVector::zeros(), dt);
            if self.blocked(&from.q, &v, dt).is_some() {
                // Even braking would enter the margin (a check that changed): stand.
                v = JointVector::zeros();
            }
        }
        let q = from.q + v * dt;
        if v.amax() > AT_REST {
            if let Some(sent) = self.awaiting.take() {
                self.latency = (sent, now_ns);
            }
        }
        let qdd = (v - before) / dt;
        self.v = v;
        if v.amax() <= AT_REST && (wanted.amax() <= AT_REST) {
            self.active = false;
            self.kind = None;
            return Some(JointState::at_rest(q));
        }
        Some(JointState { q, qd: v, qdd })
    }

    /// The joint velocity the command wants at `q`, within the caps.
    fn wanted(&self, kind: JogKind, stance: &Stance, q: &JointVector) -> JointVector {
        match kind {
            JogKind::Joint { joint, speed } => {
                let mut v = JointVector::zeros();
                if joint < JOINTS && speed.is_finite() {
                    v[joint] = speed.clamp(-self.cap[joint], self.cap[joint]);
                }
                v
            }
            JogKind::Cartesian {
                linear,
                angular,
                frame,
            } => {
                let chain = &self.chains[stance.support.index()];
                let capped = |w: [f64; 3], cap: f64| {
                    let w = Vector3::from(w);
                    let n = w.norm();
                    if n.is_finite() && n > cap {
                        w * (cap / n)
                    } else if n.is_finite() {
                        w
                    } else {
                        Vector3::zeros()
                    }
                };
                let (mut lin, mut ang) = (
                    capped(linear, JOG_LINEAR_M_S),
                    capped(angular, JOG_ANGULAR_RAD_S),
                );
                // Into the chain's base frame.
                let to_base = match frame {
                    JogFrame::World => self.root_rotation.inverse(),
                    JogFrame::End => chain.fk(q).rotation,
                };
                lin = to_base * lin;
                ang = to_base * ang;
                let x = Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z);
                let j = jacobian(chain, q);
                let jjt = j * j.transpose() + Matrix6::identity() * (DLS_DAMPING * DLS_DAMPING);
                let Some(inv) = jjt.try_inverse() else {
                    return JointVector::zeros();
                };
                let v: JointVector = j.transpose() * (inv * x);
                let scale = (0..JOINTS)
                    .map(|k| v[k].abs() / self.cap[k])
                    .fold(1.0, f64::max);
                v / scale
            }
        }
    }

    /// `from` towards `wanted` within the jog acceleration over `dt`.
    fn accelerate(&self, from: &JointVector, wanted: &JointVector, dt: f64) -> JointVector {
        JointVector::from_fn(|k, _| {
            let step = self.acceleration[k] * dt;
            from[k] + (wanted[k] - from[k]).clamp(-step, step)
        })
    }

    /// What the arm would meet moving at `v` from `q` for a tick and then braking
    /// (each joint at its jog acceleration): a joint limit or the margin of an obstacle.
    fn blocked(&self, q: &JointVector, v: &JointVector, dt: f64) -> Option<JogStop> {
        let next = q + v * dt;
        let rest =
            JointVector::from_fn(|k, _| next[k] + v[k] * v[k].abs() / (2.0 * self.acceleration[k]));
        for k in 0..JOINTS {
            let l = self.limits[k];
            let (lo, hi) = (l.min + LIMIT_SLACK_RAD, l.max - LIMIT_SLACK_RAD);
            let leaving = (rest[k] < lo && v[k] < 0.0) || (rest[k] > hi && v[k] > 0.0);
            if leaving {
                return Some(JogStop::JointLimit { joint: k });
            }
        }
        let (_, check) = self.check.as_ref()?;
        if v.amax() <= AT_REST {
            return None;
        }
        check
            .check(&rest)
            .and_then(|()| check.check(&next))
            .err()
            .map(JogStop::Contact)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::ArmModel;
    use inchworm_planner::tuning::StepTuning;

    fn setup() -> (ArmModel, World, StepTuning) {
        (
            ArmModel::preset("default").unwrap(),
            World::preset("default").unwrap(),
            StepTuning::default(),
        )
    }

    fn order(kind: JogKind, stance: Stance, check: Option<SphereCheck>) -> JogOrder {
        JogOrder {
            kind,
            sent_ns: 7,
            stance,
            check: check.map(Box::new),
        }
    }

    #[test]
    fn a_joint_jog_is_capped_accelerates_within_its_share_and_the_deadman_stops_it() {
        let (model, world, tuning) = setup();
        let planner = inchworm_planner::testing::tuned(&model, &world, &tuning);
        let stance = Stance::initial(&world);
        let mut jog = Jogger::new(&model);
        let mut s = JointState::at_rest(JointVector::from(world.home));
        let check = planner.jog_check(&stance);
        jog.take(
            order(
                JogKind::Joint {
                    joint: 0,
                    speed: 5.0,
                },
                stance,
                Some(check),
            ),
            0,
            &world,
        );
        let cap = JOG_SPEED_SHARE * model.limits[0].max_velocity;
        let accel = JOG_ACCELERATION_SHARE * model.limits[0].max_acceleration;
        let mut now = 0;
        let mut peak: f64 = 0.0;
        let mut ticks = 0;
        while let Some(next) = jog.tick(now, &s, &stance, 1e-3) {
            assert!((next.qd[0] - s.qd[0]).abs() <= accel * 1e-3 + 1e-12);
            assert!(next.qd.iter().skip(1).all(|v| *v == 0.0), "one joint only");
            peak = peak.max(next.qd[0]);
            s = next;
            now += 1_000_000;
            ticks += 1;
            assert!(ticks < 10_000);
            // Commands every 50 ms for 400 ms, then none.
            if now < 400_000_000 && now % 50_000_000 == 0 {
                let kind = JogKind::Joint {
                    joint: 0,
                    speed: 5.0,
                };
                jog.take(order(kind, stance, None), now, &world);
            }
        }
        assert!((peak - cap).abs() < 1e-9, "capped at {cap}: {peak}");
        assert!(!jog.active());
        assert_eq!(jog.stopped(), None, "the deadman ended it");
        // The last command at 350 ms is good for 200 ms, then the deceleration: at most
        // cap / accel more.
        let longest = (0.35 + DEADMAN_NS as f64 * 1e-9 + cap / accel) * 1e3 + 2.0;
        assert!(
            (ticks as f64) >= 550.0,
            "{ticks} ticks: the deadman waits 200 ms"
        );
        assert!((ticks as f64) <= longest, "{ticks} ticks");
        assert_eq!(jog.latency(), (7, 0));
    }

    #[test]
    fn a_joint_jog_stops_short_of_its_limit() {
        let (mut model, world, tuning) = setup();
        let home = JointVector::from(world.home);
        model.limits[6].max = home[6] + 0.05;
        let planner = inchworm_planner::testing::tuned(&model, &world, &tuning);
        let stance = Stance::initial(&world);
        let mut jog = Jogger::new(&model);
        let mut s = JointState::at_rest(home);
        let towards_limit = JogKind::Joint {
            joint: 6,
            speed: 0.25,
        };
        let check = Some(planner.jog_check(&stance));
        jog.take(order(towards_limit, stance, check), 0, &world);
        let mut now = 0;
        while let Some(next) = jog.tick(now, &s, &stance, 1e-3) {
            s = next;
            now += 1_000_000;
            // Commands keep coming.
            if now % 50_000_000 == 0 {
                jog.take(order(towards_limit, stance, None), now, &world);
            }
            assert!(now < 5_000_000_000);
        }
        assert_eq!(jog.stopped(), Some(JogStop::JointLimit { joint: 6 }));
        assert!(
            s.q[6] <= model.limits[6].max,
            "{} past {}",
            s.q[6],
            model.limits[6].max
        );
        assert!(
            s.q[6] > home[6] + 0.03,
            "it went most of the way: {}",
            s.q[6]
        );
    }

    #[test]
    fn a_cartesian_jog_moves_the_free_end_along_the_asked_direction() {
        let (model, world, tuning) = setup();
        let planner = inchworm_planner::testing::tuned(&model, &world, &tuning);
        let stance = Stance::initial(&world);
        let chain = Chain::new(&model, stance.support);
        let root = stance.root_in_world(&world);
        let mut jog = Jogger::new(&model);
        let home = JointVector::from(world.home);
        let mut s = JointState::at_rest(home);
        jog.take(
            order(
                JogKind::Cartesian {
                    linear: [0.0, 0.02, 0.0],
                    angular: [0.0; 3],
                    frame: JogFrame::World,
                },
                stance,
                Some(planner.jog_check(&stance)),
            ),
            0,
            &world,
        );
        let start = (root * chain.fk(&home)).translation.vector;
        let mut now = 0;
        for _ in 0..150 {
            s = jog.tick(now, &s, &stance, 1e-3).expect("jogging");
            now += 1_000_000;
        }
        let moved = (root * chain.fk(&s.q)).translation.vector - start;
        assert!(moved.y > 1e-3, "moved along +y: {moved:?}");
        assert!(
            moved.x.abs() < 0.2 * moved.y && moved.z.abs() < 0.2 * moved.y,
            "mostly along +y: {moved:?}"
        );
    }
}
