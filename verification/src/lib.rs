//! Proof of the step machine (issue 8, section 7):
//! - `step_model`: a model of the step machine, the magnets and the faults,
//!   checked exhaustively with stateright;
//! - `phase_table`: the phase changes the model allows, which the soak holds
//!   the real machine to;
//! - `soak`: a randomized soak over the real `StepMachine` and the kinematic
//!   backend, invariants on every tick (`cargo run --release -p
//!   inchworm-verification --bin soak -- --sequences 100000`).
pub mod phase_table;
pub mod soak;
pub mod step_model;
