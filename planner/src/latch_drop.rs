//! The stance after a latch the backend reports dropped (torn off under
//! load): the arm holds on whichever end is still latched. No allocation.
use crate::stance::Stance;
use inchworm_kinematics::{Chain, JointVector, Pose, World};

/// The stance to hold in once the backend's latches are `reported` (base per
/// end, `None` free), starting from the daemon's `belief`, with the arm at
/// `q`; `chains` are rooted at end 0 and end 1. `None` when no end is
/// latched: there is nothing left to hold on.
pub fn stance_after_drop(
    world: &World,
    chains: &[Chain; 2],
    belief: Stance,
    reported: [Option<usize>; 2],
    q: &JointVector,
) -> Option<Stance> {
    let support = belief.support;
    let swing = belief.swing();
    if reported[support.index()] == Some(belief.support_base) {
        // The swing end let go: the support holds, as before.
        return Some(Stance {
            swing_base: None,
            ..belief
        });
    }
    let base = reported[swing.index()]?;
    // The support let go; the swing end holds and becomes the support. Its
    // roll about its base, from where the old support put it.
    let end_pose: Pose = belief.root_in_world(world) * chains[support.index()].fk(q);
    let relative =
        world.bases[base].frame(0.0).inverse() * end_pose * swing.latch_offset().inverse();
    let r = relative.rotation;
    let roll = 2.0 * r.k.atan2(r.w);
    Some(Stance {
        support: swing,
        support_base: base,
        support_roll: roll,
        swing_base: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::{ArmEnd, ArmModel};

    fn setup() -> (World, [Chain; 2], JointVector) {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let q = JointVector::from(world.home);
        let chains = [
            Chain::new(&model, ArmEnd::End0),
            Chain::new(&model, ArmEnd::End1),
        ];
        (world, chains, q)
    }

    #[test]
    fn a_dropped_swing_end_leaves_the_support_holding() {
        let (world, chains, q) = setup();
        let belief = Stance {
            swing_base: Some(1),
            ..Stance::initial(&world)
        };
        let after = stance_after_drop(&world, &chains, belief, [Some(0), None], &q).unwrap();
        assert_eq!(after, Stance::initial(&world));
    }

    #[test]
    fn a_dropped_support_hands_over_to_the_latched_swing_end_where_it_is() {
        let (mut world, chains, q) = setup();
        // A base exactly where end 1 is at home.
        let start = Stance::initial(&world);
        let tip = start.root_in_world(&world) * chains[0].fk(&q);
        let frame = tip * ArmEnd::End1.latch_offset().inverse();
        world.bases.push(inchworm_kinematics::world::Base {
            name: "under-end-1".to_string(),
            position: frame.translation.vector.into(),
            axis: nalgebra::Unit::new_normalize(frame.rotation * nalgebra::Vector3::z()),
        });
        let base = world.bases.len() - 1;
        let belief = Stance {
            swing_base: Some(base),
            ..start
        };
        let after = stance_after_drop(&world, &chains, belief, [None, Some(base)], &q).unwrap();
        assert_eq!(after.support, ArmEnd::End1);
        assert_eq!(after.support_base, base);
        assert_eq!(after.swing_base, None);
        // The new root is where the old chain put end 1: no jump in the daemon's picture.
        let new = after.root_in_world(&world);
        assert!((new.translation.vector - tip.translation.vector).norm() < 1e-9);
        assert!(new.rotation.angle_to(&tip.rotation) < 1e-9);
        assert!(stance_after_drop(&world, &chains, belief, [None, None], &q).is_none());
    }
}
