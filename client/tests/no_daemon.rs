//! With no daemon, armctl says so plainly and exits non-zero. These live in
//! armctl's own package so that `cargo test --workspace` builds armctl beside
//! the tests (cargo builds a package's binaries for its integration tests);
//! the end-to-end tests in `tests/` then use that build.
use inchworm_tests::{run, text, unique_instance};
use std::path::Path;
use std::time::Duration;

fn armctl() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_armctl"))
}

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

#[test]
fn the_instance_flag_is_global_before_or_after_the_subcommand() {
    let instance = unique_instance("global");
    for args in [
        vec!["--instance", instance.as_str(), "status"],
        vec!["status", "--instance", instance.as_str()],
        vec!["--instance", instance.as_str(), "step", "wall", "--json"],
    ] {
        let out = run(armctl(), &args, Duration::from_secs(30));
        let stderr = text(&out.stderr);
        assert!(
            stderr.contains(&format!("no daemon answers on instance `{instance}`")),
            "{args:?}: {stderr}"
        );
        assert!(
            !stderr.contains("unexpected argument"),
            "{args:?}: {stderr}"
        );
    }
}
