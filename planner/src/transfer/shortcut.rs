//! Shortening a found path with the same edge check: random shortcuts
//! between two of its points (vertices or points inside its edges), then
//! one greedy pass that joins each kept vertex to the farthest one it sees.
use super::seed::SplitMix;
use crate::clearance::edge::edge_contact;
use crate::clearance::SphereCheck;
use inchworm_kinematics::JointVector;

/// `path` shortened in place by `tries` random shortcuts and a greedy pass.
/// Every new edge is validated; the ends stay.
pub fn shorten(
    check: &SphereCheck,
    step_m: f64,
    path: &mut Vec<JointVector>,
    rng: &mut SplitMix,
    tries: usize,
) {
    let clear = |a: &JointVector, b: &JointVector| edge_contact(check, a, b, step_m).is_none();
    for _ in 0..tries {
        let edges = path.len() - 1;
        if edges < 2 {
            break;
        }
        // Two points on different edges: `i + u` and `j + v` along the path.
        let i = rng.below(edges);
        let j = rng.below(edges);
        let (i, j) = (i.min(j), i.max(j));
        if i == j {
            continue;
        }
        let (u, v) = (rng.unit(), rng.unit());
        let a = path[i] + (path[i + 1] - path[i]) * u;
        let b = path[j] + (path[j + 1] - path[j]) * v;
        if !clear(&a, &b) {
            continue;
        }
        // The pieces from path[i] to a and from b to path[j + 1] lie on
        // validated edges already.
        path.splice(i + 1..=j, [a, b]);
    }
    let mut kept = vec![path[0]];
    let mut i = 0;
    let last = path.len() - 1;
    while i < last {
        let mut j = last;
        while j > i + 1 && !clear(&path[i], &path[j]) {
            j -= 1;
        }
        kept.push(path[j]);
        i = j;
    }
    *path = kept;
}
