//! The kinematic backend: ideal joints that track setpoints at bounded
//! velocity, end poses by forward kinematics from the latched end, and an
//! [`Electromagnet`] per end.
//!
//! Motion model:
//! - A written command's positions become the joint target. The model
//!   advances in fixed steps of at most [`KinematicOptions::max_substep_ns`];
//!   each joint moves towards its target by at most `max_velocity * dt`, so a
//!   jump in the setpoint is followed at the velocity limit, not at once.
//!   `hold` makes the current position the target. Brakes commanded on hold
//!   the joints where they are (the joint reference is ignored until they are
//!   released), which is all a brake is to an ideal joint. (The watchdog, the wire
//!   checks and the lifecycle order are the [`inchworm_backend::Driver`]'s.)
//! - Magnet commands are kept as last written: a lost link never drops the arm.
//!
//! Pose model: the root is a latched end; its world pose is the pose it had
//! when it latched, and so is every latched end's. The free end's pose is
//! `root_pose * Chain::new(model, root).fk(q)`. When the root releases and
//! the other end is latched, the root moves to the other end. When neither
//! is latched the arm floats: the last root pose is kept and
//! [`SimulatorQueries::free_floating`] says so. Joints moving in double
//! support are not resisted (no closed-chain constraint): the daemon must
//! not do that. Efforts are zero: this model has no forces.
use crate::magnet_ends::end_states;
use inchworm_backend::{
    Backend, BackendCommand, BackendError, BackendSetup, ConfiguredBackend, MeasuredState,
    SimulatorQueries,
};
use inchworm_kinematics::{
    capturing_base, ArmEnd, ArmModel, Chain, Electromagnet, JointVector, LatchChange, MagnetTiming,
    Pose, World, JOINTS,
};

const ENDS: [ArmEnd; 2] = [ArmEnd::End0, ArmEnd::End1];

/// Tuning of the kinematic backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KinematicOptions {
    /// Settle and release times of both magnets.
    pub magnet: MagnetTiming,
    /// Longest step while joints move (ns); poses and magnets are
    /// evaluated after every step.
    pub max_substep_ns: u64,
}

impl KinematicOptions {
    /// Default step: 1 ms.
    pub const DEFAULT_MAX_SUBSTEP_NS: u64 = 1_000_000;
}

impl Default for KinematicOptions {
    fn default() -> KinematicOptions {
        KinematicOptions {
            magnet: MagnetTiming::default(),
            max_substep_ns: Self::DEFAULT_MAX_SUBSTEP_NS,
        }
    }
}

/// The kinematic backend once configured: the model of one arm in one
/// world.
#[derive(Debug, Clone)]
pub struct KinematicArm {
    step_ns: u64,
    arm: ArmModel,
    world: World,
    chains: [Chain; 2],
    q: JointVector,
    qd: JointVector,
    target: JointVector,
    magnets: [Electromagnet; 2],
    magnet_commands: [bool; 2],
    /// World pose of each end's frame at the moment it latched.
    latched_pose: [Option<Pose>; 2],
    root: ArmEnd,
    root_pose: Pose,
    free_floating: bool,
    /// Model time; `None` until first advanced.
    now_ns: Option<u64>,
    /// The brakes are engaged: the joints hold.
    brakes: bool,
}

/// The kinematic backend (`--backend kinematic`), before it is configured:
/// its options.
#[derive(Debug, Clone, Default)]
pub struct KinematicBackend {
    options: KinematicOptions,
}

impl KinematicBackend {
    /// An unconfigured backend with [`KinematicOptions::default`].
    pub fn new() -> KinematicBackend {
        KinematicBackend::with_options(KinematicOptions::default())
    }

    /// An unconfigured backend with the given options.
    pub fn with_options(options: KinematicOptions) -> KinematicBackend {
        KinematicBackend { options }
    }

    /// The options this backend runs with.
    pub fn options(&self) -> &KinematicOptions {
        &self.options
    }
}

impl Backend for KinematicBackend {
    type Configured = KinematicArm;

    fn name(&self) -> &'static str {
        KinematicArm::NAME
    }

    fn configure(self, setup: &BackendSetup) -> Result<KinematicArm, BackendError> {
        Ok(KinematicArm::new(setup, self.options))
    }
}

impl ConfiguredBackend for KinematicArm {
    fn name(&self) -> &'static str {
        KinematicArm::NAME
    }

    fn advance_to(&mut self, now_ns: u64) {
        self.advance(now_ns);
    }

    fn read(&self) -> MeasuredState {
        self.measured()
    }

    fn write(&mut self, command: &BackendCommand) {
        if command.brakes && !self.brakes {
            self.hold();
        }
        self.brakes = command.brakes;
        if !command.brakes {
            self.target = command.joints.q;
        }
        self.magnet_commands = command.magnets.on;
        self.update_magnets();
    }

    fn hold(&mut self) {
        self.target = self.q;
        self.qd = JointVector::zeros();
    }
}

impl SimulatorQueries for KinematicArm {
    fn end_pose_in_world(&self, end: ArmEnd) -> Pose {
        self.end_pose(end)
    }

    fn free_floating(&self) -> bool {
        self.free_floating
    }
}

impl KinematicArm {
    /// The backend's name.
    pub const NAME: &'static str = "kinematic";

    /// The end that is currently the kinematic root.
    pub fn root(&self) -> ArmEnd {
        self.root
    }

    fn new(setup: &BackendSetup, options: KinematicOptions) -> KinematicArm {
        let timing = options.magnet;
        let BackendSetup {
            arm,
            world,
            initial,
        } = setup;
        let support = initial.support;
        let root_pose = setup.support_pose();
        let mut magnets = [Electromagnet::off(timing); 2];
        magnets[support.index()] = Electromagnet::latched(timing, initial.support_base);
        let mut magnet_commands = [false; 2];
        magnet_commands[support.index()] = true;
        let mut latched_pose = [None; 2];
        latched_pose[support.index()] = Some(root_pose);
        let chains = [Chain::new(arm, ArmEnd::End0), Chain::new(arm, ArmEnd::End1)];
        KinematicArm {
            step_ns: options.max_substep_ns.max(1),
            arm: arm.clone(),
            world: world.clone(),
            chains,
            q: initial.q,
            qd: JointVector::zeros(),
            target: initial.q,
            magnets,
            magnet_commands,
            latched_pose,
            root: support,
            root_pose,
            free_floating: false,
            now_ns: None,
            brakes: false,
        }
    }

    /// Advance the model to `now_ns`: joints towards the target in steps of
    /// at most the substep, then the magnets after every step.
    fn advance(&mut self, now_ns: u64) {
        let step_ns = self.step_ns;
        let Some(mut t) = self.now_ns else {
            self.now_ns = Some(now_ns);
            self.update_magnets();
            return;
        };
        while t < now_ns {
            let moving = self.target != self.q;
            let step_end = if moving {
                now_ns.min(t.saturating_add(step_ns))
            } else {
                now_ns
            };
            self.move_joints((step_end - t) as f64 * 1e-9);
            t = step_end;
            self.now_ns = Some(t);
            self.update_magnets();
        }
    }

    fn move_joints(&mut self, dt_s: f64) {
        if dt_s <= 0.0 {
            return;
        }
        for i in 0..JOINTS {
            let max_step = self.arm.limits[i].max_velocity * dt_s;
            let remaining = self.target[i] - self.q[i];
            if remaining.abs() <= max_step {
                // Land exactly on the target so that "at target" is exact.
                self.q[i] = self.target[i];
                self.qd[i] = remaining / dt_s;
            } else {
                let step = max_step.copysign(remaining);
                self.q[i] += step;
                self.qd[i] = step / dt_s;
            }
        }
    }

    /// World pose of an end's frame: its latch pose when latched, else
    /// forward kinematics from the root.
    fn end_pose(&self, end: ArmEnd) -> Pose {
        if let Some(pose) = self.latched_pose[end.index()] {
            return pose;
        }
        if end == self.root {
            return self.root_pose;
        }
        self.root_pose * self.chains[self.root.index()].fk(&self.q)
    }

    /// Feed both magnets the current time, commands and capturing bases;
    /// record latch poses; move the root if it let go.
    fn update_magnets(&mut self) {
        let Some(now_ns) = self.now_ns else {
            return;
        };
        for end in ENDS {
            let other = end.other();
            let occupied = self.magnets[other.index()].latched_base();
            let pose = self.end_pose(end);
            let capturing = capturing_base(&self.world, end, &pose, occupied);
            let on = self.magnet_commands[end.index()];
            match self.magnets[end.index()].update(now_ns, on, capturing) {
                Some(LatchChange::Latched { .. }) => self.latched_pose[end.index()] = Some(pose),
                Some(LatchChange::Released { .. }) => self.latched_pose[end.index()] = None,
                None => {}
            }
        }
        self.choose_root();
    }

    fn choose_root(&mut self) {
        if let Some(pose) = self.latched_pose[self.root.index()] {
            self.root_pose = pose;
            self.free_floating = false;
        } else if let Some(pose) = self.latched_pose[self.root.other().index()] {
            self.root = self.root.other();
            self.root_pose = pose;
            self.free_floating = false;
        } else {
            self.free_floating = true;
        }
    }

    fn measured(&self) -> MeasuredState {
        MeasuredState {
            time_ns: self.now_ns.unwrap_or(0),
            q: self.q,
            qd: self.qd,
            effort: JointVector::zeros(),
            ends: end_states(&self.magnets),
            fault: None,
            brakes_engaged: self.brakes,
            estop_input: false,
        }
    }
}
