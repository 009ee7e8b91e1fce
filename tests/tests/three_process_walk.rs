//! The walk as three processes over iceoryx2: armsim, armd, armctl.
use inchworm_kinematics::World;
use inchworm_tests::{latest_run, text, Station};
use std::time::Duration;

#[test]
fn three_processes_walk_two_steps_and_the_daemon_exits_cleanly() {
    let out = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let mut station = Station::start("walk3", "default", "default", out.path());
    let before = station.status();
    assert_eq!(before["phase"], "idle");
    assert_eq!(before["latched"], serde_json::json!([true, false]));

    let walk = station.armctl(
        &["walk", &world.bases[1].name, &world.bases[2].name, "--json"],
        Duration::from_secs(180),
    );
    assert!(
        walk.status.success(),
        "walk failed\nstdout:\n{}\nstderr:\n{}",
        text(&walk.stdout),
        text(&walk.stderr)
    );
    let result: serde_json::Value = serde_json::from_slice(&walk.stdout).unwrap();
    assert_eq!(result["outcome"], "succeeded");

    let after = station.status();
    assert_eq!(after["support_base"], world.bases[2].name.as_str());
    assert_eq!(after["latched_base"][1], world.bases[1].name.as_str());
    assert_eq!(after["last_goal"]["outcome"], "succeeded");

    let (status, stderr) = station.terminate_daemon();
    assert!(status.success(), "armd exit {status:?}: {stderr}");
    assert!(latest_run(out.path()).join("telemetry.csv").exists());
    assert!(latest_run(out.path()).join("summary.json").exists());
}
