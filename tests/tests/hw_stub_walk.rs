//! The walk over the hardware-driver stub: armhw (seven CiA 402 drives and
//! two magnet controllers on the simulated bus) in place of armsim, armd,
//! armctl, as three processes over iceoryx2.
use inchworm_kinematics::World;
use inchworm_tests::{armhw, run, text, Station};
use std::time::Duration;

#[test]
fn the_stub_walks_two_steps_under_armd() {
    let out = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let mut station = Station::with_backend("hwwalk", armhw(), &[], "default", out.path());
    let before = station.status();
    assert_eq!(before["latched"], serde_json::json!([true, false]));

    let walk = station.armctl(
        &["walk", &world.bases[1].name, &world.bases[2].name, "--json"],
        Duration::from_secs(180),
    );
    assert!(
        walk.status.success(),
        "walk on the stub failed\nstdout:\n{}\nstderr:\n{}",
        text(&walk.stdout),
        text(&walk.stderr)
    );
    let result: serde_json::Value = serde_json::from_slice(&walk.stdout).unwrap();
    assert_eq!(result["outcome"], "succeeded");

    let after = station.status();
    assert_eq!(after["support_base"], world.bases[2].name.as_str());
    assert_eq!(after["latched_base"][1], world.bases[1].name.as_str());

    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "armd exit {exit:?}: {stderr}");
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
