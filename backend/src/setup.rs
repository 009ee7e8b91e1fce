//! What `configure` takes: the arm, the world and where the arm starts, with
//! the one check of a setup that every backend relies on ([`BackendSetup::check`]).
use crate::error::BackendError;
use inchworm_kinematics::{ArmEnd, ArmModel, JointVector, Pose, World};

/// Where the arm is when the backend is configured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialState {
    /// Joint positions, model numbering (radians).
    pub q: JointVector,
    /// The end that starts latched (its magnet starts energised).
    pub support: ArmEnd,
    /// Index into `World::bases` of the base the support end is latched to.
    pub support_base: usize,
    /// Roll of the support end about the base axis (radians).
    pub support_roll: f64,
}

impl InitialState {
    /// The world's start: end 0 latched on `bases[0]` with `start_roll`,
    /// joints at `home`, end 1 free.
    pub fn from_world(world: &World) -> InitialState {
        InitialState {
            q: JointVector::from(world.home),
            support: ArmEnd::End0,
            support_base: 0,
            support_roll: world.start_roll,
        }
    }
}

/// Everything `configure` needs.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendSetup {
    /// The arm (DH table and joint limits).
    pub arm: ArmModel,
    /// The bases and their capture envelope.
    pub world: World,
    /// Where the arm starts.
    pub initial: InitialState,
}

impl BackendSetup {
    /// A setup starting where the world says ([`InitialState::from_world`]).
    pub fn at_world_start(arm: ArmModel, world: World) -> BackendSetup {
        let initial = InitialState::from_world(&world);
        BackendSetup {
            arm,
            world,
            initial,
        }
    }

    /// Refuses a setup no backend can start from: a world without bases, an
    /// unknown support base, a non-finite roll, an initial joint outside its
    /// limits.
    pub fn check(&self) -> Result<(), BackendError> {
        let BackendSetup {
            arm,
            world,
            initial,
        } = self;
        if world.bases.is_empty() {
            return Err(BackendError::WorldWithoutBases {
                world: world.name.clone(),
            });
        }
        if initial.support_base >= world.bases.len() {
            return Err(BackendError::UnknownBase {
                index: initial.support_base,
                count: world.bases.len(),
                world: world.name.clone(),
            });
        }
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
        Ok(())
    }

    /// World pose of the support end's frame at the start (call after
    /// [`BackendSetup::check`]).
    pub fn support_pose(&self) -> Pose {
        self.world.bases[self.initial.support_base].frame(self.initial.support_roll)
            * self.initial.support.latch_offset()
    }
}
