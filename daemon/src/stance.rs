//! Which end holds the arm to the station, and where.
use inchworm_kinematics::{ArmEnd, Pose, World};

/// The arm's contact with the station: the support end (the kinematic root),
/// the base it is latched on with its roll about the base axis, and the base
/// the swing end is latched on, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    pub support: ArmEnd,
    pub support_base: usize,
    pub support_roll: f64,
    pub swing_base: Option<usize>,
}

impl Stance {
    /// The start of every run: end 0 latched on the first base, end 1 free.
    pub fn initial(world: &World) -> Stance {
        Stance {
            support: ArmEnd::End0,
            support_base: 0,
            support_roll: world.start_roll,
            swing_base: None,
        }
    }

    pub fn swing(&self) -> ArmEnd {
        self.support.other()
    }

    /// World pose of the support end's frame (the chain's base frame).
    pub fn root_in_world(&self, world: &World) -> Pose {
        world.bases[self.support_base].frame(self.support_roll) * self.support.latch_offset()
    }

    /// Base each end is latched on (index by end), `None` when free.
    pub fn latched_bases(&self) -> [Option<usize>; 2] {
        let mut out = [None, None];
        out[self.support.index()] = Some(self.support_base);
        out[self.swing().index()] = self.swing_base;
        out
    }
}

/// Index of the joint next to `end` in model numbering.
pub fn joint_next_to(end: ArmEnd) -> usize {
    match end {
        ArmEnd::End0 => 0,
        ArmEnd::End1 => 6,
    }
}
