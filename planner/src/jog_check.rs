//! The planner's collision check for a jog: the sphere check the transfer search
//! samples with, rooted at the support end where it stands, keeping the planner's
//! clearance margin from solids and between links. armd builds it when a jog is
//! accepted (it allocates) and the loop runs it every jogging tick (it does not).
use crate::clearance::{Keep, SphereCheck};
use crate::stance::Stance;
use crate::step_plan::Planner;
use inchworm_kinematics::Chain;

impl Planner<'_> {
    /// The check of configurations of the arm standing in `stance`: clear means every
    /// link keeps [`StepTuning::clearance_margin`](crate::tuning::StepTuning) from every
    /// solid and every non-neighbouring link.
    pub fn jog_check(&self, stance: &Stance) -> SphereCheck {
        let chain = Chain::new(self.model, stance.support);
        let root = stance.root_in_world(self.world);
        let margin = self.tuning.clearance_margin;
        let keep = Keep {
            solid: margin,
            link: margin,
        };
        SphereCheck::new(&self.collision_model(), self.world, chain, &root, keep)
    }
}
