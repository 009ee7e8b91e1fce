//! The short soak CI runs: a few dozen random sequences over the real step
//! machine and kinematic backend, every invariant checked on every tick.
//! (`cargo run --release -p inchworm-verification --bin soak -- --sequences 100000` is the long one.)
use inchworm_verification::soak::{FaultKind, Soak};

#[test]
fn random_commands_and_faults_break_no_invariant() {
    let f = Soak::default_presets().run(1, 40);
    eprintln!("{f:#?}");
    assert_eq!(f.violation_count(), 0, "{:#?}", f.first_violations);
    // The run exercised what it claims to.
    assert_eq!(f.sequences, 40);
    assert!(
        f.goals_accepted >= 20,
        "{} goals accepted",
        f.goals_accepted
    );
    assert!(f.faults.len() >= 4, "fault kinds injected: {:?}", f.faults);
    assert!(
        f.faults.contains_key(&FaultKind::NewIncarnation)
            || f.faults.contains_key(&FaultKind::BackendSilence)
    );
    assert!(
        f.outcomes.keys().any(|k| k == "succeeded"),
        "{:?}",
        f.outcomes
    );
    assert!(
        f.outcomes.keys().any(|k| k.starts_with("aborted")),
        "{:?}",
        f.outcomes
    );
    let outcomes: u64 = f.outcomes.values().sum();
    assert_eq!(outcomes, f.goals_accepted, "one outcome per accepted goal");
}
