//! Issue 21: payloads from 0 to 2000 kg at end 1 on the physics backend, each walked
//! with the demo over the real binaries. Each step succeeds or aborts (never a torn
//! latch), no telemetry row has both ends unlatched, and what the user is told matches
//! the telemetry. 2000 kg is beyond what an arm file may carry (1000 kg): refused at
//! start, naming `payload_kg`. The planner slows a heavy payload's step until both the
//! support latch and the joint motors carry it within their margins
//! (`planner/src/latch_load.rs`), so a payload up to 1000 kg walks, slowly; a step that
//! still falls behind aborts as a tracking error with the arm on its support.
//!
//! CI (`cargo test -p inchworm-tests --test payload_sweep`) runs 200 kg, the payload that
//! tore the latch before the motors were counted (its first step slowed from 4.6 s to
//! about 17 s), and 2000 kg, which is refused. The whole sweep, with 1000 kg and its first
//! step of about 70 s, is `cargo test -p inchworm-tests --test payload_sweep -- --ignored`.
use inchworm_tests::{armctl, run, run_demo, text, unique_instance, Telemetry};
use std::time::Duration;

/// Every payload of the sweep (kg).
const SWEEP_KG: [u32; 9] = [0, 50, 100, 200, 300, 500, 700, 1000, 2000];
/// The ones CI runs: the heaviest accepted payload walks for over a minute, so it is
/// left to the whole sweep.
const CI_KG: [u32; 2] = [200, 2000];

#[test]
fn the_payload_that_tore_succeeds_or_aborts_on_a_latch_and_one_too_heavy_is_refused() {
    for kg in CI_KG {
        walk_with_payload(kg);
    }
}

#[test]
#[ignore = "the whole sweep takes minutes: cargo test -p inchworm-tests --test payload_sweep -- --ignored"]
fn every_payload_of_the_sweep_succeeds_or_aborts_on_a_latch() {
    for kg in SWEEP_KG {
        walk_with_payload(kg);
    }
}

fn walk_with_payload(kg: u32) {
    let dir = tempfile::tempdir().unwrap();
    let arm = dir.path().join("carrying.toml");
    let default_arm = include_str!("../../config/arms/default.toml");
    let carrying = default_arm.replacen(
        "name = \"default\"",
        &format!("name = \"carrying\"\npayload_kg = {kg}.0"),
        1,
    );
    assert_ne!(
        carrying, default_arm,
        "precondition: the payload line went in"
    );
    std::fs::write(&arm, carrying).unwrap();
    if kg > 1000 {
        // Refused at start, before the demo reports anything.
        let instance = unique_instance(&format!("payload{kg}"));
        let out_dir = dir.path().join("out");
        let refused = run(
            armctl(),
            &[
                "demo",
                "--json",
                "--instance",
                &instance,
                "--out",
                out_dir.to_str().unwrap(),
                "--backend",
                "physics",
                "--arm",
                arm.to_str().unwrap(),
            ],
            Duration::from_secs(60),
        );
        let err = text(&refused.stderr);
        assert!(!refused.status.success(), "{kg} kg: {err}");
        assert!(
            err.contains("payload_kg") && err.contains(&kg.to_string()),
            "{err}"
        );
        println!("payload {kg} kg: refused at start: {}", err.trim());
        return;
    }
    let demo = run_demo(
        &format!("payload{kg}"),
        &["--backend", "physics", "--arm", arm.to_str().unwrap()],
    );
    let report = &demo.report;
    let said = format!(
        "{kg} kg\nstdout:\n{}\nstderr:\n{}",
        text(&demo.out.stdout),
        text(&demo.out.stderr)
    );
    assert!(
        matches!(demo.out.status.code(), Some(0 | 1)),
        "the walk succeeds or fails, no crash: {said}"
    );
    let steps = report["steps"].as_array().expect("steps");
    assert!(!steps.is_empty(), "{said}");
    for step in steps {
        let outcome = step["outcome"].as_str().unwrap();
        let cause = step["cause"].as_str().unwrap();
        assert!(
            outcome == "succeeded" || outcome == "aborted",
            "{kg} kg: {step}"
        );
        assert_eq!(
            outcome == "succeeded",
            cause == "none",
            "{kg} kg: a cause exactly when it did not succeed: {step}"
        );
        assert_ne!(
            cause, "latch-dropped",
            "{kg} kg: nothing tears a latch: {step}"
        );
    }

    let t = Telemetry::read(&demo.run_dir.join("telemetry.csv"));
    assert!(t.len() > 100, "{kg} kg: only {} rows", t.len());
    for i in 0..t.len() {
        assert!(
            t.get(i, "latched0") > 0.5 || t.get(i, "latched1") > 0.5,
            "{kg} kg: row {i}: both ends unlatched"
        );
    }
    // What the report says of the arm at the end is what the telemetry shows.
    let last = t.len() - 1;
    for end in 0..2 {
        let column = format!("latched{end}");
        assert_eq!(
            report["final"]["latched"][end] == true,
            t.get(last, &column) > 0.5,
            "{kg} kg: end {end} at the end: report {report}"
        );
    }
    // A reason that names the end the arm holds on names a latched one.
    for step in steps {
        let reason = step["reason"].as_str().unwrap();
        for end in 0..2 {
            if reason.contains(&format!("holding on end {end}")) {
                assert!(
                    t.get(last, &format!("latched{end}")) > 0.5,
                    "{kg} kg: `{reason}` but end {end} is not latched"
                );
            }
        }
    }
    let outcomes: Vec<String> = steps
        .iter()
        .map(|s| {
            format!(
                "{} in {:.1} s ({})",
                s["outcome"],
                s["duration_s"].as_f64().unwrap_or(f64::NAN),
                s["reason"]
            )
        })
        .collect();
    println!(
        "payload {kg} kg: {}; {} telemetry rows, every one on a latch",
        outcomes.join(", "),
        t.len()
    );
    let aborted = steps.iter().any(|s| s["outcome"] == "aborted");
    assert_eq!(
        demo.out.status.code() == Some(0),
        !aborted,
        "{kg} kg: the exit code agrees with the steps: {said}"
    );
}
