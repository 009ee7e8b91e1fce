//! The physics backend (`--backend physics`): the rigid-body arm of
//! [`super::model`], driven by the motors of [`super::motors`], held by the
//! latches of [`super::latch`], stepped at a fixed step of at most 1 ms.
use super::brakes;
use super::latch;
use super::model::RapierArm;
use super::motors;
use super::options::PhysicsOptions;
use super::reference::MotorReference;
use crate::magnet_ends::end_states;
use inchworm_backend::{
    Backend, BackendCommand, BackendError, BackendFault, BackendSetup, ConfiguredBackend,
    MeasuredState, SimulatorQueries,
};
use inchworm_kinematics::{
    capturing_base, ArmEnd, ArmModel, Chain, Electromagnet, JointVector, LatchChange, MagnetTiming,
    Pose, World, JOINTS,
};
use inchworm_protocol::FaultCode;
use nalgebra::Vector3;
use rapier3d_f64::prelude::ImpulseJointHandle;

const ENDS: [ArmEnd; 2] = [ArmEnd::End0, ArmEnd::End1];

/// The physics backend once configured: the rigid-body model of one arm
/// in one world.
pub struct PhysicsArm {
    options: PhysicsOptions,
    arm: ArmModel,
    world: World,
    rapier: RapierArm,
    magnets: [Electromagnet; 2],
    magnet_commands: [bool; 2],
    welds: [Option<ImpulseJointHandle>; 2],
    /// What the motors pull to (see [`MotorReference`]).
    reference: MotorReference,
    now_ns: Option<u64>,
    fault: Option<BackendFault>,
    /// The end whose latch dropped, while that fault stands.
    dropped: Option<ArmEnd>,
    /// The brakes are engaged (the motors are the brakes, see [`brakes`]).
    brakes: bool,
    /// Where each braked joint is held.
    brake_anchor: JointVector,
}

/// The physics backend (`--backend physics`), before it is configured: its
/// options.
pub struct PhysicsBackend {
    options: PhysicsOptions,
    timing: MagnetTiming,
}

impl Default for PhysicsBackend {
    fn default() -> PhysicsBackend {
        PhysicsBackend::new()
    }
}

impl PhysicsBackend {
    /// An unconfigured backend with [`PhysicsOptions::default`].
    pub fn new() -> PhysicsBackend {
        PhysicsBackend::with_options(PhysicsOptions::default())
    }

    /// An unconfigured backend with `options`.
    pub fn with_options(options: PhysicsOptions) -> PhysicsBackend {
        PhysicsBackend {
            options,
            timing: MagnetTiming::default(),
        }
    }

    /// The options it runs with.
    pub fn options(&self) -> &PhysicsOptions {
        &self.options
    }
}

impl PhysicsArm {
    /// The backend's name.
    pub const NAME: &'static str = "physics";

    /// Push on an end with a constant external force (N, world frame) from
    /// now on (zero removes it): a test's hand pulling on the arm.
    pub fn set_external_force(&mut self, end: ArmEnd, force: Vector3<f64>) {
        let sim = &mut *self;
        let handle = sim.rapier.end_body(end);
        let body = &mut sim.rapier.bodies[handle];
        body.reset_forces(true);
        body.add_force(super::convert::vector_to_rapier(&force), true);
    }

    /// Total linear momentum (kg m/s) and angular momentum about the world
    /// origin (kg m^2/s) of the arm's links.
    pub fn momentum(&self) -> (Vector3<f64>, Vector3<f64>) {
        let rapier = &self.rapier;
        let mut linear = Vector3::zeros();
        let mut angular = Vector3::zeros();
        for handle in rapier.links {
            let body = &rapier.bodies[handle];
            let m = body.mass();
            let v = super::convert::vector_from_rapier(body.linvel());
            let com = super::convert::vector_from_rapier(body.center_of_mass());
            let w = body.angvel();
            let spin = super::convert::vector_from_rapier(
                body.mass_properties()
                    .effective_world_inv_inertia
                    .inverse_unchecked()
                    * w,
            );
            linear += v * m;
            angular += com.cross(&(v * m)) + spin;
        }
        (linear, angular)
    }

    /// Kinetic energy of the links (J).
    pub fn kinetic_energy(&self) -> f64 {
        let rapier = &self.rapier;
        rapier
            .links
            .iter()
            .map(|h| {
                let body = &rapier.bodies[*h];
                let (l, a) = (body.linvel(), body.angvel());
                let spin = body
                    .mass_properties()
                    .effective_world_inv_inertia
                    .inverse_unchecked()
                    * a;
                0.5 * body.mass() * l.dot(l) + 0.5 * a.dot(spin)
            })
            .sum()
    }

    /// Switch every motor off (zero stiffness, damping and torque), for the
    /// free-floating truth checks.
    pub fn motors_off(&mut self) {
        self.options.stiffness = [0.0; JOINTS];
        self.options.damping = [0.0; JOINTS];
        self.options.torque_limit = [0.0; JOINTS];
        let options = self.options;
        let sim = &mut *self;
        let (q, qd) = (sim.reference.q, sim.reference.qd);
        motors::set_reference(&mut sim.rapier, &sim.arm, &q, &qd, &options);
    }

    /// Give every link a velocity (m/s, rad/s in the world frame), for the
    /// free-floating truth checks.
    pub fn push_links(&mut self, linear: Vector3<f64>, angular: Vector3<f64>) {
        let sim = &mut *self;
        for (k, handle) in sim.rapier.links.into_iter().enumerate() {
            let body = &mut sim.rapier.bodies[handle];
            let spin = angular * (1.0 + k as f64 * 0.1);
            body.set_linvel(super::convert::vector_to_rapier(&linear), true);
            body.set_angvel(super::convert::vector_to_rapier(&spin), true);
        }
    }
}

impl Backend for PhysicsBackend {
    type Configured = PhysicsArm;

    fn name(&self) -> &'static str {
        PhysicsArm::NAME
    }

    fn configure(self, setup: &BackendSetup) -> Result<PhysicsArm, BackendError> {
        let BackendSetup {
            arm,
            world,
            initial,
        } = setup;
        let support_pose = setup.support_pose();
        let end0_pose = match initial.support {
            ArmEnd::End0 => support_pose,
            ArmEnd::End1 => support_pose * Chain::new(arm, ArmEnd::End0).fk(&initial.q).inverse(),
        };
        let mut rapier = RapierArm::new(arm, &initial.q, &end0_pose, &self.options);
        let mut welds = [None; 2];
        welds[initial.support.index()] = Some(latch::weld(&mut rapier, initial.support));
        let mut magnets = [Electromagnet::off(self.timing); 2];
        magnets[initial.support.index()] =
            Electromagnet::latched(self.timing, initial.support_base);
        let mut magnet_commands = [false; 2];
        magnet_commands[initial.support.index()] = true;
        Ok(PhysicsArm {
            options: self.options,
            arm: arm.clone(),
            world: world.clone(),
            rapier,
            magnets,
            magnet_commands,
            welds,
            reference: MotorReference::at_rest(initial.q),
            now_ns: None,
            fault: None,
            dropped: None,
            brakes: false,
            brake_anchor: initial.q,
        })
    }
}

impl ConfiguredBackend for PhysicsArm {
    fn name(&self) -> &'static str {
        PhysicsArm::NAME
    }

    fn advance_to(&mut self, now_ns: u64) {
        let options = self.options;
        let sim = &mut *self;
        let Some(mut t) = sim.now_ns else {
            sim.now_ns = Some(now_ns);
            sim.update_magnets(now_ns);
            return;
        };
        while t + options.step_ns <= now_ns {
            sim.rapier.step();
            t += options.step_ns;
            if sim.brakes {
                let (rapier, arm) = (&mut sim.rapier, &sim.arm);
                if brakes::slip(rapier, arm, &mut sim.brake_anchor, &options) {
                    sim.reference = MotorReference::at_rest(sim.brake_anchor);
                }
            }
            sim.check_welds(t, &options);
            sim.update_magnets(t);
        }
        sim.now_ns = Some(t);
        sim.check_tracking(&options);
    }

    fn read(&self) -> MeasuredState {
        let sim = self;
        let (q, qd, effort) = if sim.brakes {
            brakes::torques(&sim.rapier, &sim.arm, &sim.brake_anchor, &sim.options)
        } else {
            motors::measure(
                &sim.rapier,
                &sim.arm,
                &sim.reference.q,
                &sim.reference.qd,
                &sim.options,
            )
        };
        MeasuredState {
            time_ns: sim.now_ns.unwrap_or(0),
            q,
            qd,
            effort,
            ends: end_states(&sim.magnets),
            fault: sim.fault,
            brakes_engaged: sim.brakes,
            estop_input: false,
        }
    }

    fn write(&mut self, command: &BackendCommand) {
        let options = self.options;
        let sim = &mut *self;
        if command.brakes != sim.brakes {
            sim.switch_brakes(command.brakes, &options);
        }
        if sim.brakes {
            // Braked: the joints hold where the brakes hold them; only the magnets follow.
            sim.take_magnet_commands(command);
            return;
        }
        let limits = sim.arm.limits;
        let step_s = options.step_ns as f64 * 1e-9;
        let joints = &command.joints;
        let at = sim.reference;
        let (rapier, arm) = (&sim.rapier, &sim.arm);
        let measure = || {
            let (q, qd, _) = motors::measure(rapier, arm, &at.q, &at.qd, &options);
            (q, qd)
        };
        sim.reference
            .take((&joints.q, &joints.qd), &limits, step_s, measure);
        let (q, qd) = (sim.reference.q, sim.reference.qd);
        motors::set_reference(&mut sim.rapier, &sim.arm, &q, &qd, &options);
        sim.take_magnet_commands(command);
    }

    fn hold(&mut self) {
        let options = self.options;
        let sim = &mut *self;
        if sim.brakes {
            return;
        }
        let r = sim.reference;
        let (q, _, _) = motors::measure(&sim.rapier, &sim.arm, &r.q, &r.qd, &options);
        sim.reference = MotorReference::at_rest(q);
        let (q, qd) = (sim.reference.q, sim.reference.qd);
        motors::set_reference(&mut sim.rapier, &sim.arm, &q, &qd, &options);
    }
}

impl SimulatorQueries for PhysicsArm {
    fn end_pose_in_world(&self, end: ArmEnd) -> Pose {
        self.rapier.end_pose(end)
    }

    fn free_floating(&self) -> bool {
        self.welds.iter().all(Option::is_none)
    }
}

impl PhysicsArm {
    /// The magnet commands of `command`, and the acknowledgement of a dropped latch.
    fn take_magnet_commands(&mut self, command: &BackendCommand) {
        self.magnet_commands = command.magnets.on;
        if let Some(end) = self.dropped {
            if !command.magnets.is_on(end) {
                // The daemon has switched the dropped end's magnet off: acknowledged.
                self.dropped = None;
                self.fault = None;
            }
        }
        if let Some(now) = self.now_ns {
            self.update_magnets(now);
        }
    }

    /// Engage the brakes where the joints stand, or release them into motors
    /// holding there.
    fn switch_brakes(&mut self, engage: bool, options: &PhysicsOptions) {
        let here = if self.brakes {
            brakes::torques(&self.rapier, &self.arm, &self.brake_anchor, options).0
        } else {
            let r = self.reference;
            motors::measure(&self.rapier, &self.arm, &r.q, &r.qd, options).0
        };
        self.reference = MotorReference::at_rest(here);
        self.brakes = engage;
        if engage {
            self.brake_anchor = here;
            brakes::engage(&mut self.rapier, &self.arm, &here, options);
            if matches!(self.fault.map(|f| f.code), Some(FaultCode::TrackingError)) {
                self.fault = None;
            }
        } else {
            motors::set_reference(
                &mut self.rapier,
                &self.arm,
                &here,
                &JointVector::zeros(),
                options,
            );
        }
    }

    /// Feed both magnets the time, their commands and the capturing bases;
    /// weld on a latch, unweld on a release.
    fn update_magnets(&mut self, now_ns: u64) {
        for end in ENDS {
            let occupied = self.magnets[end.other().index()].latched_base();
            let pose = self.rapier.end_pose(end);
            let capturing = capturing_base(&self.world, end, &pose, occupied);
            let on = self.magnet_commands[end.index()];
            match self.magnets[end.index()].update(now_ns, on, capturing) {
                Some(LatchChange::Latched { .. }) => {
                    self.welds[end.index()] = Some(latch::weld(&mut self.rapier, end));
                }
                Some(LatchChange::Released { .. }) => {
                    if let Some(handle) = self.welds[end.index()].take() {
                        latch::release(&mut self.rapier, handle);
                    }
                }
                None => {}
            }
        }
    }

    /// Break a weld whose load exceeds the holding limits, and report it.
    fn check_welds(&mut self, now_ns: u64, options: &PhysicsOptions) {
        for end in ENDS {
            let Some(handle) = self.welds[end.index()] else {
                continue;
            };
            let (force, torque) = latch::load(&self.rapier, handle);
            let share = options.holding_share[end.index()];
            let (holding_force, holding_torque) = (
                options.holding_force_n * share,
                options.holding_torque_nm * share,
            );
            if force <= holding_force && torque <= holding_torque {
                continue;
            }
            latch::release(&mut self.rapier, handle);
            self.welds[end.index()] = None;
            let base = self.magnets[end.index()].tear_off(now_ns);
            self.dropped = Some(end);
            self.fault = Some(BackendFault::formatted(
                FaultCode::LatchDropped,
                format_args!(
                    "end {} tore off base {}: {force:.0} N, {torque:.1} N m beyond the holding {:.0} N, {:.0} N m",
                    end.index(),
                    base.map_or(-1, |b| b as i64),
                    holding_force,
                    holding_torque
                ),
            ));
        }
    }

    /// A joint far from its reference is a tracking fault while it lasts
    /// (a dropped latch outranks it).
    fn check_tracking(&mut self, options: &PhysicsOptions) {
        if self.dropped.is_some() || self.brakes {
            // A braked joint follows no reference.
            return;
        }
        let r = &self.reference;
        let (q, _, _) = motors::measure(&self.rapier, &self.arm, &r.q, &r.qd, options);
        let worst = (0..JOINTS)
            .map(|j| (j, (q[j] - r.q[j]).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        self.fault = match worst {
            Some((j, error)) if error > options.tracking_fault_rad => Some(BackendFault::formatted(
                FaultCode::TrackingError,
                format_args!(
                    "joint {} is {error:.3} rad from its reference, beyond {:.3} rad: the motors cannot move this load",
                    j + 1,
                    options.tracking_fault_rad
                ),
            )),
            _ => None,
        };
    }
}
