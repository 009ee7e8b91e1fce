//! A latch that is never confirmed (the base outside the capture envelope): the latch is
//! retried, then the goal is aborted with a reason, and the support end still holds.
//!
//! armd refuses a backend whose world differs from its own (`setup_mismatch.rs`), so the
//! misplaced base is played by a backend that fails every latch (`scripted_backend`).
use inchworm_kinematics::World;
use inchworm_tests::scripted_backend::ScriptedBackend;
use inchworm_tests::{text, wait_for_daemon, Station};
use std::time::Duration;

#[test]
fn a_base_just_outside_the_envelope_aborts_after_retries_and_the_support_holds() {
    let dir = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let station = Station::daemon_only("envelope", &dir.path().join("out"));
    let _backend = ScriptedBackend::start(&station.instance, &world);
    wait_for_daemon(&station.instance, Duration::from_secs(60));

    let step = station.armctl(
        &["step", &world.bases[1].name, "--json"],
        Duration::from_secs(120),
    );
    assert!(
        !step.status.success(),
        "the step should not succeed: {}",
        text(&step.stdout)
    );
    let result: serde_json::Value = serde_json::from_slice(&step.stdout).expect("JSON outcome");
    assert_eq!(result["outcome"], "aborted");
    assert_eq!(result["cause"], "latch-not-confirmed", "{result}");
    let reason = result["reason"].as_str().unwrap();
    assert!(reason.ends_with("after 3 attempts"), "{reason}");

    let status = station.status();
    assert_eq!(
        status["latched"],
        serde_json::json!([true, false]),
        "{status}"
    );
    assert_eq!(status["support_base"], world.bases[0].name.as_str());
    assert_eq!(status["phase"], "idle");
}
