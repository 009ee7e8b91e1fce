//! What a node of the route search stands for, and the search's lower bound.
use crate::stance::Stance;
use crate::step_plan::Planner;
use inchworm_kinematics::JointVector;
use std::collections::VecDeque;
use std::f64::consts::TAU;

/// How the arm holds its bases, coarsely: the support end's roll about its
/// base axis, binned as the planner's latch candidates are (`roll_candidates`
/// evenly spaced rolls), and the signs of the inner joints 2 to 6, which the
/// closed-form branches (shoulder, elbow, wrist flips) and the values tried
/// for the locked end joint set apart. Two ways of holding the same two bases
/// in different classes are different nodes of the search; within one class
/// the first reached stands for the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PostureClass {
    pub roll_bin: usize,
    /// Bit j-1 set when joint j+1 (model numbering 2..=6) is at zero or above.
    pub inner_signs: u8,
}

impl PostureClass {
    pub fn of(stance: &Stance, q: &JointVector, roll_bins: usize) -> PostureClass {
        let bins = roll_bins.max(1);
        let bin = (stance.support_roll / (TAU / bins as f64)).round() as i64;
        let inner_signs = (1..q.len() - 1)
            .filter(|&j| q[j] >= 0.0)
            .fold(0u8, |bits, j| bits | (1 << (j - 1)));
        PostureClass {
            roll_bin: bin.rem_euclid(bins as i64) as usize,
            inner_signs,
        }
    }
}

/// The fewest steps from each base as the support to a stance with an end on
/// the target, counted over the bases alone: a step can only land within the
/// arm's span of its support base (the rule `Planner::within_span` refuses
/// by), so the hops between bases no farther apart than the span bound the
/// steps from below. `None` for a base from which no chain of hops gets there.
#[derive(Debug, Clone)]
pub struct SpanHops {
    /// The arm's span (m), measured once.
    pub reach: f64,
    hops: Vec<Option<usize>>,
}

impl SpanHops {
    pub fn toward(planner: &Planner, target: usize) -> SpanHops {
        let reach = planner.model.span();
        let bases = &planner.world.bases;
        let mut hops = vec![None; bases.len()];
        hops[target] = Some(0);
        let mut queue = VecDeque::from([target]);
        while let Some(at) = queue.pop_front() {
            let next = hops[at].map(|h| h + 1);
            for (b, base) in bases.iter().enumerate() {
                if hops[b].is_none() && (base.position - bases[at].position).norm() <= reach {
                    hops[b] = next;
                    queue.push_back(b);
                }
            }
        }
        SpanHops { reach, hops }
    }

    /// Steps still needed at least once the support end stands on `base`.
    pub fn from(&self, base: usize) -> Option<usize> {
        self.hops[base]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::{ArmEnd, ArmModel, World};

    #[test]
    fn rolls_bin_like_the_latch_candidates_and_joint_signs_split_the_branches() {
        let stance = |roll: f64| Stance {
            support: ArmEnd::End0,
            support_base: 0,
            support_roll: roll,
            swing_base: None,
        };
        let q = JointVector::from_column_slice(&[0.3, -0.4, 0.5, -0.6, 0.7, -0.8, 0.9]);
        let a = PostureClass::of(&stance(TAU / 12.0 * 3.0 + 1e-9), &q, 12);
        assert_eq!(a.roll_bin, 3);
        assert_eq!(
            a.inner_signs, 0b01010,
            "joints 3 and 5 are at or above zero"
        );
        assert_eq!(PostureClass::of(&stance(-TAU / 12.0), &q, 12).roll_bin, 11);
        assert_eq!(PostureClass::of(&stance(TAU), &q, 12).roll_bin, 0);
        let mut flipped = q;
        flipped[2] = -flipped[2];
        assert_ne!(
            PostureClass::of(&stance(0.0), &flipped, 12),
            PostureClass::of(&stance(0.0), &q, 12)
        );
        flipped = q;
        flipped[0] = -flipped[0];
        assert_eq!(
            PostureClass::of(&stance(0.0), &flipped, 12),
            PostureClass::of(&stance(0.0), &q, 12),
            "the end joints are the roll's, not the branch's"
        );
    }

    #[test]
    fn span_hops_count_the_bases_between_and_none_beyond_every_span() {
        let model = ArmModel::preset("default").unwrap();
        let mut text = String::from(
            "name = \"row\"\nstart_roll = 0.0\nhome = [0.0, 0.3, 0.6, -1.2, 0.6, 0.3, 0.0]\n[envelope]\nposition_tolerance = 0.005\nangle_tolerance = 0.05\n",
        );
        for (i, x) in [0.0, 0.6, 1.2, 1.8, 5.0].iter().enumerate() {
            text.push_str(&format!(
                "[[base]]\nname = \"b{i}\"\nposition = [{x}, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n"
            ));
        }
        let world = World::from_toml_str(&text, "row.toml").unwrap();
        let planner = crate::testing::planner(&model, &world);
        let hops = SpanHops::toward(&planner, 3);
        assert!(hops.reach > 0.6 && hops.reach < 1.2, "{}", hops.reach);
        assert_eq!(
            (0..5).map(|b| hops.from(b)).collect::<Vec<_>>(),
            vec![Some(3), Some(2), Some(1), Some(0), None]
        );
    }
}
