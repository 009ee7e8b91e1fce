//! The walk as three processes over iceoryx2: armsim, armd, armctl.
use inchworm_tests::armsim;
use inchworm_tests::walk::{walks_two_steps_under_armd, Backend};

#[test]
fn three_processes_walk_two_steps_and_the_daemon_exits_cleanly() {
    walks_two_steps_under_armd(
        "walk3",
        Backend {
            binary: armsim(),
            args: &["--world", "default"],
        },
    );
}
