//! On the physics backend, a payload the motors cannot carry through the step
//! (1000 kg at end 1; 300 kg aborts the same way on a loaded machine and may walk,
//! slowed, on a quiet one) ends the walk's goal `aborted` with the reason, never in a silent
//! stall, and the arm still holds on its base: the daemon holds the lagging arm
//! where it is instead of decelerating along the path ahead of it (which, at
//! 1000 kg, had the motors pull the support end off its base). The planner slows
//! a heavy payload's step (`planner/src/latch_load.rs`), so the arm may now reach
//! the target and fail to settle there instead of falling behind on the way:
//! either cause is a truthful reason.
use inchworm_tests::{run_demo, text};

#[test]
fn a_payload_beyond_the_motors_aborts_the_step_and_the_arm_stays_latched() {
    for kg in [300, 1000] {
        payload_aborts_and_the_arm_stays_latched(kg);
    }
}

fn payload_aborts_and_the_arm_stays_latched(kg: u32) {
    let dir = tempfile::tempdir().unwrap();
    let arm = dir.path().join("heavy.toml");
    let text_of_default = include_str!("../../config/arms/default.toml");
    let heavy = text_of_default.replacen(
        "name = \"default\"",
        &format!("name = \"heavy\"\npayload_kg = {kg}.0"),
        1,
    );
    assert_ne!(
        heavy, text_of_default,
        "precondition: the payload line went in"
    );
    std::fs::write(&arm, heavy).unwrap();
    let demo = run_demo(
        "heavy-payload",
        &["--backend", "physics", "--arm", arm.to_str().unwrap()],
    );
    let report = &demo.report;
    let steps = report["steps"].as_array().expect("steps");
    let said = format!(
        "{kg} kg\nstdout:\n{}\nstderr:\n{}",
        text(&demo.out.stdout),
        text(&demo.out.stderr)
    );
    if kg == 300 && demo.out.status.code() == Some(0) {
        // Slowed by the latch-load rule, 300 kg may walk on a quiet machine: then
        // every step succeeded, and the arm ends latched.
        assert!(steps.iter().all(|s| s["outcome"] == "succeeded"), "{said}");
        assert_eq!(report["final"]["latched"][0], true, "{said}");
        return;
    }
    assert_eq!(demo.out.status.code(), Some(1), "the walk fails: {said}");
    assert_eq!(steps.len(), 1, "the walk stops at the first step: {report}");
    assert_eq!(steps[0]["outcome"], "aborted", "{report}");
    let cause = steps[0]["cause"].as_str().unwrap();
    assert!(
        cause == "tracking-error" || cause == "latch-not-confirmed",
        "{kg} kg: the cause says why: {}",
        steps[0]
    );
    // The arm still holds on the base it started on.
    assert_eq!(report["final"]["latched"][0], true, "{kg} kg: {report}");
}
