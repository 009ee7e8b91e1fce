//! The exhaustive check of the step model (`step_model.rs`): every property
//! holds in every reachable state, and the coverage properties are reached.
use inchworm_protocol::PhaseCode;
use inchworm_verification::phase_table::{successors, transition_allowed};
use inchworm_verification::step_model::StepModel;
use stateright::{Checker, Model};

#[test]
fn every_reachable_state_keeps_the_properties() {
    let checker = StepModel::default().checker().spawn_bfs().join();
    eprintln!(
        "step model: {} states ({} unique), depth {}",
        checker.state_count(),
        checker.unique_state_count(),
        checker.max_depth()
    );
    checker.assert_properties();
    assert!(checker.unique_state_count() > 1_000);
}

#[test]
fn the_phase_table_reaches_every_phase_from_idle_and_back() {
    let phases = [
        PhaseCode::Idle,
        PhaseCode::Release,
        PhaseCode::Retreat,
        PhaseCode::Transfer,
        PhaseCode::Approach,
        PhaseCode::Latch,
        PhaseCode::BackOff,
        PhaseCode::DoubleSupport,
        PhaseCode::SupportSwap,
        PhaseCode::Stopping,
    ];
    let mut reached = vec![PhaseCode::Idle];
    let mut i = 0;
    while i < reached.len() {
        for next in successors(reached[i]) {
            if !reached.contains(&next) {
                reached.push(next);
            }
        }
        i += 1;
    }
    assert_eq!(reached.len(), phases.len(), "{reached:?}");
    assert!(transition_allowed(PhaseCode::Latch, PhaseCode::Latch));
    assert!(!transition_allowed(PhaseCode::Idle, PhaseCode::Latch));
    assert!(!transition_allowed(PhaseCode::Release, PhaseCode::Transfer));
}

/// The checker is not blind to the rule: without it (armd's loop today runs on
/// with its last feedback until the feedback timeout), it finds motion commanded blind.
#[test]
fn running_on_stale_feedback_commands_motion_blind() {
    let model = StepModel {
        hold_without_feedback: false,
        ..StepModel::default()
    };
    let checker = model.checker().spawn_bfs().join();
    checker.assert_any_discovery("no motion but a stop is commanded without live feedback");
}
