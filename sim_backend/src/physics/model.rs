//! Building the rigid-body arm: eight bodies (end 0's housing, then the link
//! each joint turns) placed by forward kinematics, with mass and inertia
//! from the arm model ([`super::options::body_masses`]), joined by seven revolute impulse
//! joints, in a rapier world with no colliders (no contact model).
//!
//! Double support is a closed loop, which a rapier multibody cannot hold. So
//! every joint here is an impulse joint (maximal coordinates) and each latch
//! is one more: a fixed joint between an end's body and the ground. Single
//! support, double support and floating are then the same model with one,
//! two or no latch joints; a support swap only removes a constraint, so
//! nothing is re-rooted and no pose or velocity can jump.
use super::convert::{to_rapier, vector_to_rapier};
use super::options::{body_masses, PhysicsOptions};
use inchworm_kinematics::link_mass::BOOM_RADIUS_M;
use inchworm_kinematics::{ArmEnd, ArmModel, DhRow, JointVector, Pose, JOINTS};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

/// The DH transform of one row at joint value `q`:
/// `Rz(offset + sign q) Tz(d) Tx(a) Rx(alpha)`.
pub fn dh_transform(row: &DhRow, q: f64) -> Pose {
    let theta = row.offset + row.sign * q;
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(0.0, 0.0, theta),
    ) * Isometry3::from_parts(
        Translation3::new(row.a, 0.0, row.d),
        UnitQuaternion::identity(),
    ) * Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(row.alpha, 0.0, 0.0),
    )
}

/// The rapier state of the arm.
pub struct RapierArm {
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub joints: ImpulseJointSet,
    pub multibodies: MultibodyJointSet,
    pub islands: IslandManager,
    pub broad_phase: BroadPhaseBvh,
    pub narrow_phase: NarrowPhase,
    pub pipeline: PhysicsPipeline,
    pub ccd: CCDSolver,
    pub soft_bodies: SoftBodySet,
    pub parameters: IntegrationParameters,
    pub gravity: Vector,
    /// The fixed body latches attach to (at the world origin).
    pub ground: RigidBodyHandle,
    /// Body k: 0 = end 0's housing, k = the link joint k turns (7 = end 1's).
    pub links: [RigidBodyHandle; JOINTS + 1],
    /// Joint k + 1 between links k and k + 1.
    pub revolutes: [ImpulseJointHandle; JOINTS],
}

impl RapierArm {
    /// The arm at joints `q` with end 0's frame at `end0_pose` in the world.
    pub fn new(
        arm: &ArmModel,
        q: &JointVector,
        end0_pose: &Pose,
        options: &PhysicsOptions,
    ) -> RapierArm {
        let mut bodies = RigidBodySet::new();
        let joints = ImpulseJointSet::new();
        let ground = bodies.insert(RigidBodyBuilder::fixed());
        let masses = body_masses(arm);
        let mut frames = [Pose::identity(); JOINTS + 1];
        for k in 0..JOINTS {
            frames[k + 1] = frames[k] * dh_transform(&arm.rows[k], q[k]);
        }
        let links: [RigidBodyHandle; JOINTS + 1] = std::array::from_fn(|k| {
            // The segment from the previous frame's origin to this one, in this frame.
            let previous_origin = if k == 0 {
                Vector3::zeros()
            } else {
                (frames[k].inverse() * frames[k - 1]).translation.vector
            };
            let [ix, iy, iz] = masses[k].inertia_kg_m2;
            let mut mass = MassProperties::new(
                vector_to_rapier(&(previous_origin / 2.0)),
                masses[k].mass_kg,
                Vector::new(ix, iy, iz),
            );
            if k == JOINTS && arm.payload_kg > 0.0 {
                // A solid ball of the boom's radius at end 1's frame.
                mass += MassProperties::new(
                    Vector::ZERO,
                    arm.payload_kg,
                    Vector::splat(arm.payload_kg * BOOM_RADIUS_M * BOOM_RADIUS_M * 0.4),
                );
            }
            bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_rapier(&(end0_pose * frames[k])))
                    .additional_mass_properties(mass)
                    .can_sleep(false),
            )
        });
        let mut joints = joints;
        let revolutes: [ImpulseJointHandle; JOINTS] = std::array::from_fn(|j| {
            let joint = super::motors::revolute(arm, j, q[j], 0.0, options);
            joints.insert(links[j], links[j + 1], joint, true)
        });
        let parameters = IntegrationParameters {
            dt: options.step_ns as f64 * 1e-9,
            num_solver_iterations: options.solver_iterations,
            num_internal_pgs_iterations: options.pgs_iterations,
            warmstart_joints: options.warmstart_joints,
            ..IntegrationParameters::default()
        };
        RapierArm {
            bodies,
            colliders: ColliderSet::new(),
            joints,
            multibodies: MultibodyJointSet::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            pipeline: PhysicsPipeline::new(),
            ccd: CCDSolver::new(),
            soft_bodies: SoftBodySet::new(),
            parameters,
            gravity: Vector::new(options.gravity[0], options.gravity[1], options.gravity[2]),
            ground,
            links,
            revolutes,
        }
    }

    /// One fixed step.
    pub fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.parameters,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibodies,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    /// The body an end's frame belongs to.
    pub fn end_body(&self, end: ArmEnd) -> RigidBodyHandle {
        match end {
            ArmEnd::End0 => self.links[0],
            ArmEnd::End1 => self.links[JOINTS],
        }
    }

    /// World pose of an end's frame.
    pub fn end_pose(&self, end: ArmEnd) -> Pose {
        super::convert::from_rapier(self.bodies[self.end_body(end)].position())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::Chain;

    #[test]
    fn the_dh_product_is_the_chain_s_forward_kinematics() {
        let arm = ArmModel::preset("default").expect("default arm");
        let q = JointVector::from([0.3, -0.7, 1.1, 2.0, -2.5, 0.4, 3.5]);
        let mut pose = Pose::identity();
        for k in 0..JOINTS {
            pose *= dh_transform(&arm.rows[k], q[k]);
        }
        let fk = Chain::new(&arm, ArmEnd::End0).fk(&q);
        assert!((pose.translation.vector - fk.translation.vector).norm() < 1e-12);
        assert!(pose.rotation.angle_to(&fk.rotation) < 1e-12);
    }
}
