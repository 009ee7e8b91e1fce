//! Every fuzz target fed random bytes and mutations of its seed: none may
//! panic or break what a successful decode promises.
use inchworm_fuzz::targets::TARGETS;
use proptest::prelude::*;

fn target(name: &str) -> &'static inchworm_fuzz::targets::Target {
    TARGETS.iter().find(|t| t.name == name).expect("target")
}

fn check(name: &str, bytes: &[u8], edits: &[(usize, u8)]) {
    let t = target(name);
    (t.run)(bytes);
    // The same edits applied to a valid input reach past the first checks.
    let mut seeded = (t.seed)();
    for &(at, value) in edits {
        if !seeded.is_empty() {
            let i = at % seeded.len();
            seeded[i] = value;
        }
    }
    (t.run)(&seeded);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn world_files(bytes in proptest::collection::vec(any::<u8>(), 0..512),
                   edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8)) {
        check("world", &bytes, &edits);
    }

    #[test]
    fn arm_files(bytes in proptest::collection::vec(any::<u8>(), 0..512),
                 edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8)) {
        check("arm", &bytes, &edits);
    }

    #[test]
    fn command_requests(bytes in proptest::collection::vec(any::<u8>(), 0..700),
                        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8)) {
        check("command", &bytes, &edits);
    }

    #[test]
    fn setpoints(bytes in proptest::collection::vec(any::<u8>(), 0..256),
                 edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8)) {
        check("setpoint", &bytes, &edits);
    }

    #[test]
    fn feedback(bytes in proptest::collection::vec(any::<u8>(), 0..512),
                edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8)) {
        check("feedback", &bytes, &edits);
    }
}

#[test]
fn every_seed_is_valid_and_passes_its_target() {
    for t in &TARGETS {
        (t.run)(&(t.seed)());
    }
}
