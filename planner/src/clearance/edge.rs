//! Validating a straight joint-space edge with the sphere check, coarse to
//! fine: samples in bisection order (the middle first, then the quarters,
//! ...), [`BATCH`] at a time, so a blocked edge is usually refused after a
//! few samples. Adjacent samples are close enough that no point of any link
//! moves more than `step` between them (kinematics' per-link reach bound),
//! (and no link moves more than `step` against another), so every point of
//! the edge is within `step / 2` of a checked sample: an edge whose samples
//! keep `margin + step / 2` keeps `margin` everywhere along it.
use super::{Contact, Keep, SphereCheck, BATCH};
use inchworm_kinematics::JointVector;

/// The clearance a sample must keep for an edge sampled `step` apart to
/// keep `margin` everywhere: half a step more, from solids and between links
/// (the step bounds their relative motion too).
pub fn sample_keep(margin: f64, step: f64) -> Keep {
    Keep {
        solid: margin + 0.5 * step,
        link: margin + 0.5 * step,
    }
}

/// Interior samples of an edge split into `intervals`, in bisection order:
/// each index once, those of the coarsest level first.
pub fn bisection_order(intervals: usize) -> impl Iterator<Item = usize> {
    let top = intervals.next_power_of_two();
    std::iter::successors(Some(top), |s| (*s > 1).then_some(s / 2))
        .flat_map(move |stride| (stride..intervals).step_by(2 * stride))
}

/// How many intervals the edge from `a` to `b` is split into so that no
/// link point moves more than `step` across one.
pub fn intervals(check: &SphereCheck, a: &JointVector, b: &JointVector, step: f64) -> usize {
    (check.displacement_bound(a, b) / step).ceil().max(1.0) as usize
}

/// The first contact along the edge from `a` to `b` (both ends already
/// checked), or `None` when every interior sample keeps clear. The check
/// must have been built with [`sample_keep`] of `step`.
pub fn edge_contact(
    check: &SphereCheck,
    a: &JointVector,
    b: &JointVector,
    step: f64,
) -> Option<Contact> {
    let n = intervals(check, a, b, step);
    let delta = b - a;
    let mut order = bisection_order(n);
    loop {
        let mut batch = [JointVector::zeros(); BATCH];
        let mut len = 0;
        for (slot, i) in batch.iter_mut().zip(order.by_ref()) {
            *slot = a + delta * (i as f64 / n as f64);
            len += 1;
        }
        if len == 0 {
            return None;
        }
        if let Some((_, contact)) = check.first_contact(&batch[..len]) {
            return Some(contact);
        }
    }
}

#[cfg(test)]
mod order_tests {
    use super::bisection_order;

    #[test]
    fn bisection_visits_every_interior_sample_once_coarsest_first() {
        for n in 1..70 {
            let order: Vec<usize> = bisection_order(n).collect();
            let mut sorted = order.clone();
            sorted.sort();
            assert_eq!(sorted, (1..n).collect::<Vec<_>>(), "n = {n}");
            if n == 8 {
                assert_eq!(order, vec![4, 2, 6, 1, 3, 5, 7]);
            }
        }
    }
}
