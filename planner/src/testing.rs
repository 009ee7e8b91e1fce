//! Planners for tests, examples and benchmarks: an arm and a world, planned
//! with the default tuning (or a given one) at armd's default rate, built in
//! one place instead of in every test file.
use crate::step_plan::Planner;
use crate::tuning::StepTuning;
use inchworm_kinematics::{ArmModel, World};

/// The tick period the planners here rehearse at: armd's default 1 kHz.
pub const DT: f64 = 1e-3;

/// [`StepTuning::DEFAULT`], for planners that borrow it.
pub static DEFAULT_TUNING: StepTuning = StepTuning::DEFAULT;

/// `model` in `world` with the default tuning, at [`DT`].
pub fn planner<'a>(model: &'a ArmModel, world: &'a World) -> Planner<'a> {
    tuned(model, world, &DEFAULT_TUNING)
}

/// `model` in `world` with `tuning`, at [`DT`].
pub fn tuned<'a>(model: &'a ArmModel, world: &'a World, tuning: &'a StepTuning) -> Planner<'a> {
    Planner {
        model,
        world,
        tuning,
        dt: DT,
    }
}
