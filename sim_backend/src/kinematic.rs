//! The kinematic backend: ideal joints that track setpoints at bounded
//! velocity, end poses by forward kinematics from the latched end, and an
//! [`Electromagnet`] per end.
//!
//! Motion model:
//! - An applied setpoint becomes the joint target. Between calls the model
//!   advances in sub-steps of at most [`KinematicOptions::max_substep_ns`];
//!   each joint moves towards its target by at most `max_velocity * dt`, so a
//!   jump in the setpoint is followed at the velocity limit, not at once.
//! - Command watchdog: when no setpoint has been applied for
//!   [`KinematicOptions::hold_timeout_ns`], the target becomes the current
//!   position (the arm holds). A refused setpoint and `deactivate` hold at
//!   once. Magnet commands are kept as last applied: a lost link never drops
//!   the arm.
//!
//! Pose model: the root is a latched end; its world pose is the pose it had
//! when it latched, and so is every latched end's. The free end's pose is
//! `root_pose * Chain::new(model, root).fk(q)`. When the root releases and
//! the other end is latched, the root moves to the other end. When neither
//! is latched the arm floats: the last root pose is kept and
//! [`MeasuredState::free_floating`] is set. Joints moving in double support
//! are not resisted (no closed-chain constraint): the daemon must not do that.
use crate::backend::{Backend, BackendSetup, EndState, MeasuredState};
use crate::capture::capturing_base;
use crate::electromagnet::{Electromagnet, LatchChange, MagnetTiming};
use crate::error::BackendError;
use crate::setpoint_validation::validate_setpoint;
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, JointVector, Pose, World, JOINTS};
use inchworm_protocol::{Setpoint, SetpointVerdict};

const ENDS: [ArmEnd; 2] = [ArmEnd::End0, ArmEnd::End1];

/// Tuning of the kinematic backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KinematicOptions {
    /// Settle and release times of both magnets.
    pub magnet: MagnetTiming,
    /// Without a setpoint for this long, the arm holds (ns).
    pub hold_timeout_ns: u64,
    /// Longest sub-step while joints move (ns); poses and magnets are
    /// evaluated after every sub-step.
    pub max_substep_ns: u64,
}

impl KinematicOptions {
    /// Default command watchdog: 50 ms.
    pub const DEFAULT_HOLD_TIMEOUT_NS: u64 = 50_000_000;
    /// Default sub-step: 1 ms.
    pub const DEFAULT_MAX_SUBSTEP_NS: u64 = 1_000_000;
}

impl Default for KinematicOptions {
    fn default() -> KinematicOptions {
        KinematicOptions {
            magnet: MagnetTiming::default(),
            hold_timeout_ns: Self::DEFAULT_HOLD_TIMEOUT_NS,
            max_substep_ns: Self::DEFAULT_MAX_SUBSTEP_NS,
        }
    }
}

/// The model state once configured.
#[derive(Debug, Clone)]
struct ArmSimulation {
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
    /// Model time; `None` until the first `activate` or `read`.
    now_ns: Option<u64>,
    /// When the watchdog makes the arm hold, if a setpoint is being tracked.
    hold_deadline_ns: Option<u64>,
}

/// The kinematic backend (`--backend kinematic`).
#[derive(Debug, Clone)]
pub struct KinematicBackend {
    options: KinematicOptions,
    simulation: Option<ArmSimulation>,
    active: bool,
}

impl Default for KinematicBackend {
    fn default() -> KinematicBackend {
        KinematicBackend::new()
    }
}

impl KinematicBackend {
    /// An unconfigured backend with [`KinematicOptions::default`].
    pub fn new() -> KinematicBackend {
        KinematicBackend::with_options(KinematicOptions::default())
    }

    /// An unconfigured backend with the given options.
    pub fn with_options(options: KinematicOptions) -> KinematicBackend {
        KinematicBackend {
            options,
            simulation: None,
            active: false,
        }
    }

    /// A backend configured with `setup` (not yet active).
    pub fn configured(
        setup: BackendSetup,
        options: KinematicOptions,
    ) -> Result<KinematicBackend, BackendError> {
        let mut backend = KinematicBackend::with_options(options);
        backend.configure(setup)?;
        Ok(backend)
    }

    /// The options this backend runs with.
    pub fn options(&self) -> &KinematicOptions {
        &self.options
    }

    /// The end that is currently the kinematic root, once configured.
    pub fn root(&self) -> Option<ArmEnd> {
        self.simulation.as_ref().map(|s| s.root)
    }

    fn simulation_mut(
        &mut self,
        operation: &'static str,
    ) -> Result<&mut ArmSimulation, BackendError> {
        self.simulation
            .as_mut()
            .ok_or(BackendError::NotConfigured { operation })
    }
}

impl Backend for KinematicBackend {
    fn name(&self) -> &'static str {
        "kinematic"
    }

    fn configure(&mut self, setup: BackendSetup) -> Result<(), BackendError> {
        if self.active {
            return Err(BackendError::ConfigureWhileActive);
        }
        self.simulation = Some(ArmSimulation::new(setup, self.options.magnet)?);
        Ok(())
    }

    fn activate(&mut self, now_ns: u64) -> Result<(), BackendError> {
        if self.active {
            return Err(BackendError::AlreadyActive);
        }
        let options = self.options;
        let simulation = self
            .simulation
            .as_mut()
            .ok_or(BackendError::ActivateBeforeConfigure)?;
        simulation.advance(now_ns, &options)?;
        self.active = true;
        Ok(())
    }

    fn read(&mut self, now_ns: u64) -> Result<MeasuredState, BackendError> {
        let options = self.options;
        let simulation = self.simulation_mut("read")?;
        simulation.advance(now_ns, &options)?;
        Ok(simulation.measured())
    }

    fn write(&mut self, setpoint: &Setpoint, now_ns: u64) -> Result<SetpointVerdict, BackendError> {
        let options = self.options;
        let active = self.active;
        let simulation = self.simulation_mut("write")?;
        if !active {
            return Err(BackendError::NotActive { operation: "write" });
        }
        simulation.advance(now_ns, &options)?;
        let verdict = validate_setpoint(setpoint, &simulation.arm.limits);
        if verdict == SetpointVerdict::Applied {
            simulation.target = JointVector::from(setpoint.q);
            simulation.magnet_commands = [setpoint.magnet(0), setpoint.magnet(1)];
            simulation.hold_deadline_ns = Some(now_ns.saturating_add(options.hold_timeout_ns));
            simulation.update_magnets();
        } else {
            simulation.hold();
        }
        Ok(verdict)
    }

    fn deactivate(&mut self) -> Result<(), BackendError> {
        if !self.active {
            return Err(BackendError::NotActive {
                operation: "deactivate",
            });
        }
        if let Some(simulation) = self.simulation.as_mut() {
            simulation.hold();
        }
        self.active = false;
        Ok(())
    }

    fn end_pose_in_world(&self, end: ArmEnd) -> Result<Pose, BackendError> {
        let simulation = self
            .simulation
            .as_ref()
            .ok_or(BackendError::NotConfigured {
                operation: "end_pose_in_world",
            })?;
        Ok(simulation.end_pose(end))
    }
}

impl ArmSimulation {
    fn new(setup: BackendSetup, timing: MagnetTiming) -> Result<ArmSimulation, BackendError> {
        let BackendSetup {
            arm,
            world,
            initial,
        } = setup;
        if world.bases.is_empty() {
            return Err(BackendError::WorldWithoutBases {
                world: world.name.clone(),
            });
        }
        let Some(base) = world.bases.get(initial.support_base) else {
            return Err(BackendError::UnknownBase {
                index: initial.support_base,
                count: world.bases.len(),
                world: world.name.clone(),
            });
        };
        if !initial.support_roll.is_finite() {
            return Err(BackendError::InitialRollNotFinite {
                roll: initial.support_roll,
            });
        }
        for (joint, (value, limits)) in initial.q.iter().zip(arm.limits.iter()).enumerate() {
            if !(value.is_finite() && *value >= limits.min && *value <= limits.max) {
                return Err(BackendError::InitialJointOutsideLimits {
                    joint,
                    value: *value,
                    min: limits.min,
                    max: limits.max,
                });
            }
        }
        let support = initial.support;
        let root_pose = base.frame(initial.support_roll) * support.latch_offset();
        let mut magnets = [Electromagnet::off(timing); 2];
        magnets[support.index()] = Electromagnet::latched(timing, initial.support_base);
        let mut magnet_commands = [false; 2];
        magnet_commands[support.index()] = true;
        let mut latched_pose = [None; 2];
        latched_pose[support.index()] = Some(root_pose);
        let chains = [
            Chain::new(&arm, ArmEnd::End0),
            Chain::new(&arm, ArmEnd::End1),
        ];
        Ok(ArmSimulation {
            arm,
            world,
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
            hold_deadline_ns: None,
        })
    }

    /// Stop where the joints are now.
    fn hold(&mut self) {
        self.target = self.q;
        self.hold_deadline_ns = None;
    }

    /// Advance the model to `now_ns`: joints towards the target in sub-steps,
    /// the watchdog, the magnets.
    fn advance(&mut self, now_ns: u64, options: &KinematicOptions) -> Result<(), BackendError> {
        let Some(mut t) = self.now_ns else {
            self.now_ns = Some(now_ns);
            self.update_magnets();
            return Ok(());
        };
        if now_ns < t {
            return Err(BackendError::TimeWentBackwards {
                previous_ns: t,
                now_ns,
            });
        }
        while t < now_ns {
            let moving = self.target != self.q;
            let mut step_end = if moving {
                now_ns.min(t.saturating_add(options.max_substep_ns.max(1)))
            } else {
                now_ns
            };
            if let Some(deadline) = self.hold_deadline_ns {
                if deadline > t && deadline < step_end {
                    step_end = deadline;
                }
            }
            self.move_joints((step_end - t) as f64 * 1e-9);
            t = step_end;
            self.now_ns = Some(t);
            if self.hold_deadline_ns.is_some_and(|deadline| t >= deadline) {
                self.hold();
            }
            self.update_magnets();
        }
        Ok(())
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
        let end_state = |end: ArmEnd| {
            let magnet = &self.magnets[end.index()];
            EndState {
                magnet_on: magnet.is_on(),
                latched_base: magnet.latched_base(),
                latch_failed: magnet.latch_failed(),
            }
        };
        MeasuredState {
            time_ns: self.now_ns.unwrap_or(0),
            q: self.q,
            qd: self.qd,
            ends: [end_state(ArmEnd::End0), end_state(ArmEnd::End1)],
            free_floating: self.free_floating,
        }
    }
}
