//! The short soak CI runs: a dozen random sequences (about 120,000 ticks) over the
//! real step machine, supervisor and kinematic backend, every invariant checked on
//! every tick. Every fault kind is injected in these seeds.
//! (`cargo run --release -p inchworm-verification --bin soak -- --sequences 100000` is the long one.)
use inchworm_verification::soak::{FaultKind, Soak};

#[test]
fn random_commands_and_faults_break_no_invariant() {
    let f = Soak::default_presets().run(1, 12);
    eprintln!("{f:#?}");
    assert_eq!(f.violation_count(), 0, "{:#?}", f.first_violations);
    // The run exercised what it claims to.
    assert_eq!(f.sequences, 12);
    assert!(
        f.goals_accepted >= 10,
        "{} goals accepted",
        f.goals_accepted
    );
    for kind in [
        FaultKind::LatchFailure,
        FaultKind::BackendSilence,
        FaultKind::MagnetDrop,
        FaultKind::RefusedSetpoints,
        FaultKind::NewIncarnation,
    ] {
        assert!(
            f.faults.contains_key(&kind),
            "{kind:?} not injected: {:?}",
            f.faults
        );
    }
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
