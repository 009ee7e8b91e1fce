//! The planner: everything decided before the arm moves, as pure code (no threads, no I/O,
//! no iceoryx2). armd runs it for every goal; armctl runs the same code for `plan` and `route`.
//!
//! - `step_plan`: one step (release, retreat, transfer, approach, latch) and a walk of steps.
//! - `transfer_path`: the joint-space transfer between retreat and approach.
//! - `cartesian_track`: the retimed straight-line moves (retreat, approach) and their tracking.
//! - `stance`: which end holds which base; `latch_drop`: the stance after a torn latch.
//! - `latch_load`: a payload's step slowed to keep the support latch within its rating.
//! - `sequence`: a sequence's typed entries, its dry run and its wire form.
//! - `route`: the search for a sequence of steps to a base; `tuning`: the planner's numbers.
//! - `testing` (hidden): planners for tests, examples and benchmarks.

pub mod cartesian_track;
pub mod clearance;
pub mod jog_check;
pub mod latch_drop;
pub mod latch_load;
pub mod route;
pub mod sequence;
pub mod stance;
pub mod step_plan;
#[doc(hidden)]
pub mod testing;
pub mod transfer;
pub mod transfer_path;
pub mod tuning;
