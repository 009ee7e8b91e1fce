//! A base just outside the capture envelope: the latch is retried, then the
//! goal is aborted with a reason, and the support end still holds.
use inchworm_kinematics::World;
use inchworm_tests::{text, world_toml, Station};
use std::time::Duration;

#[test]
fn a_base_just_outside_the_envelope_aborts_after_retries_and_the_support_holds() {
    let dir = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    // The simulator's second base sits 1.5 tolerances away from where the daemon believes it is.
    let mut shifted = world.clone();
    let tol = world.envelope.position_tolerance;
    let b = &mut shifted.bases[1];
    let sideways = b
        .axis
        .cross(&nalgebra::Vector3::new(0.3, 0.5, 0.8))
        .normalize();
    b.position += sideways * (1.5 * tol);
    let sim_world = dir.path().join("sim_world.toml");
    std::fs::write(&sim_world, world_toml(&shifted)).unwrap();
    let station = Station::start(
        "envelope",
        sim_world.to_str().unwrap(),
        "default",
        &dir.path().join("out"),
    );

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
    let reason = result["reason"].as_str().unwrap();
    assert!(
        reason.contains("latch not confirmed") && reason.contains("3 attempts"),
        "{reason}"
    );

    let status = station.status();
    assert_eq!(
        status["latched"],
        serde_json::json!([true, false]),
        "{status}"
    );
    assert_eq!(status["support_base"], world.bases[0].name.as_str());
    assert_eq!(status["phase"], "idle");
}
