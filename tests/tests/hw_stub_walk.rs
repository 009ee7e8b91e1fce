//! The walk over the hardware-driver stub: armhw (seven CiA 402 drives and
//! two magnet controllers on the simulated bus) in place of armsim, armd,
//! armctl, as three processes over iceoryx2.
use inchworm_tests::walk::{walks_two_steps_under_armd, Backend};
use inchworm_tests::{armhw, run, text};
use std::time::Duration;

#[test]
fn the_stub_walks_two_steps_under_armd() {
    walks_two_steps_under_armd(
        "hwwalk",
        Backend {
            binary: armhw(),
            args: &[],
        },
    );
}

#[test]
fn armhw_refuses_a_cycle_time_that_is_not_125_us_times_a_power_of_two() {
    let out = run(armhw(), &["--cycle-us", "1500"], Duration::from_secs(60));
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("1500") && stderr.contains("125 us times a power of two"),
        "{stderr}"
    );
}

#[test]
fn armhw_refuses_a_malformed_injection_naming_it() {
    let out = run(
        armhw(),
        &["--inject", "drive-fault:joint=9,at=1"],
        Duration::from_secs(60),
    );
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("joint=9") && stderr.contains("1 to 7"),
        "{stderr}"
    );
}
