//! What the step tests share: the in-process walker, the per-tick clearance
//! check that does not use the planner's, and the random-station generator.
#![allow(dead_code)]
pub mod random_station;
pub mod tick_clearance;
pub mod walker;
