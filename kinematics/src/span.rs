//! The arm's span: the largest distance between the two end frames over the joint range.
//!
//! Computed numerically and deterministically: the distance between the
//! origins of DH frames 0 and 7 is sampled on a grid over joints 2..6 (and
//! joint 7 when `a7 != 0`; joint 1 turns about an axis through the base
//! origin and never changes it), 9 values per joint across the joint range
//! (one turn when the range exceeds a turn), then the best samples are
//! refined by coordinate ascent with a halving step down to 1e-7 rad,
//! staying inside the limits.
use crate::{
    chain::{ArmEnd, Chain},
    model::ArmModel,
    JointVector, JOINTS,
};
use std::f64::consts::PI;

const SAMPLES: usize = 9;
const REFINED: usize = 8;

fn sample_range(model: &ArmModel, j: usize) -> (f64, f64) {
    let limits = &model.limits[j];
    if limits.max - limits.min >= 2.0 * PI {
        (-PI, PI)
    } else {
        (limits.min, limits.max)
    }
}

pub fn span(model: &ArmModel) -> f64 {
    let chain = Chain::new(model, ArmEnd::End0);
    let distance = |q: &JointVector| chain.fk(q).translation.vector.norm();
    let active: [bool; JOINTS] = std::array::from_fn(|j| {
        let moves = model.limits[j].max > model.limits[j].min;
        match j {
            0 => false,
            j if j == JOINTS - 1 => moves && model.rows[j].a != 0.0,
            _ => moves,
        }
    });
    let start: JointVector =
        JointVector::from_fn(|j, _| 0.0_f64.clamp(model.limits[j].min, model.limits[j].max));
    let active_joints: Vec<usize> = (0..JOINTS).filter(|&j| active[j]).collect();
    let total = SAMPLES.pow(active_joints.len() as u32);
    let mut best: Vec<(f64, JointVector)> = Vec::with_capacity(REFINED + 1);
    for index in 0..total {
        let mut q = start;
        let mut rest = index;
        for &j in &active_joints {
            let (lo, hi) = sample_range(model, j);
            let step = (hi - lo) / SAMPLES as f64;
            q[j] = lo + step * ((rest % SAMPLES) as f64 + 0.5);
            rest /= SAMPLES;
        }
        let value = distance(&q);
        if best.len() < REFINED || value > best[best.len() - 1].0 {
            best.push((value, q));
            best.sort_by(|a, b| b.0.total_cmp(&a.0));
            best.truncate(REFINED);
        }
    }
    let mut result = 0.0_f64;
    for (mut value, mut q) in best {
        let mut step = 2.0 * PI / SAMPLES as f64;
        while step > 1e-7 {
            let mut improved = false;
            for &j in &active_joints {
                for direction in [1.0, -1.0] {
                    let mut trial = q;
                    trial[j] =
                        (q[j] + direction * step).clamp(model.limits[j].min, model.limits[j].max);
                    let trial_value = distance(&trial);
                    if trial_value > value {
                        value = trial_value;
                        q = trial;
                        improved = true;
                    }
                }
            }
            if !improved {
                step *= 0.5;
            }
        }
        result = result.max(value);
    }
    result
}
