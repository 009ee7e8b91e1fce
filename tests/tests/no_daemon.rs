//! With no daemon, armctl says so plainly and exits non-zero.
use inchworm_tests::{armctl, run, text, unique_instance};
use std::time::Duration;

#[test]
fn commands_without_a_daemon_say_so_and_fail() {
    let instance = unique_instance("nobody");
    for args in [vec!["status"], vec!["step", "wall"], vec!["stop"]] {
        let mut all = args.clone();
        all.extend(["--instance", instance.as_str()]);
        let out = run(armctl(), &all, Duration::from_secs(30));
        assert!(!out.status.success(), "{args:?} succeeded without a daemon");
        assert!(
            text(&out.stderr).contains("no daemon"),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
}
