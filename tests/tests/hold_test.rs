//! The hold test of a new latch, over the real binaries on the physics backend: end 1's
//! magnet made weak (`armsim --inject weak-magnet:end=1`, a twentieth of the rating),
//! the first step of the default walk latches end 1 on the wall, the daemon's pull on
//! the new latch tears it, and the goal ends `aborted` with `hold-test-failed` before
//! the support swap: end 0 still latched on the floor, its magnet never off, and at no
//! row of the telemetry both ends free. The same step with a magnet of full strength
//! passes the test and succeeds.
use inchworm_tests::{armsim, latest_run, text, Station, Telemetry};
use serde_json::Value;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(180);

fn step_wall(test: &str, backend_args: &[&str]) -> (Value, Telemetry, Value) {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::with_backend(test, armsim(), backend_args, "default", out.path());
    let step = station.armctl(&["step", "wall", "--json"], LONG);
    let said = format!(
        "stdout:\n{}\nstderr:\n{}",
        text(&step.stdout),
        text(&step.stderr)
    );
    let answer: Value = serde_json::from_slice(&step.stdout)
        .unwrap_or_else(|e| panic!("armctl step printed no JSON ({e}): {said}"));
    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "{stderr}");
    let run = latest_run(out.path());
    let t = Telemetry::read(&run.join("telemetry.csv"));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    (answer, t, summary)
}

/// The summary's trend row of end 1 on the wall: one latch, its hold test as `result`.
fn assert_trend(summary: &Value, result: &str) {
    let trend = summary["latch_trend"].as_array().expect("latch_trend");
    let row = trend
        .iter()
        .find(|r| r["end"] == 1 && r["base"] == "wall")
        .unwrap_or_else(|| panic!("no row of end 1 on the wall: {trend:?}"));
    assert_eq!(row["latches"], 1, "{row}");
    let (passed, failed) = if result == "passed" { (1, 0) } else { (0, 1) };
    assert_eq!(row["hold_tests_passed"], passed, "{row}");
    assert_eq!(row["hold_tests_failed"], failed, "{row}");
    assert!(row["time_to_latch_s_mean"].as_f64().unwrap() > 0.0, "{row}");
}

/// Every row: at least one end latched, and end 0 (the support) latched with its magnet on.
fn assert_support_kept(t: &Telemetry) {
    assert!(!t.is_empty());
    for i in 0..t.len() {
        assert!(
            t.get(i, "latched0") > 0.5 || t.get(i, "latched1") > 0.5,
            "row {i}: both ends free"
        );
        assert!(t.get(i, "latched0") > 0.5, "row {i}: the support let go");
        assert!(
            t.get(i, "magnet0") > 0.5,
            "row {i}: the support's magnet was off"
        );
    }
}

#[test]
fn a_weak_magnet_fails_its_hold_test_and_the_support_is_never_released() {
    let (weak, t, summary) = step_wall(
        "holdweak",
        &["--backend", "physics", "--inject", "weak-magnet:end=1"],
    );
    println!("weak magnet: {weak}");
    assert_eq!(weak["outcome"], "aborted", "{weak}");
    assert_eq!(weak["cause"], "hold-test-failed", "{weak}");
    let reason = weak["reason"].as_str().unwrap();
    assert!(
        reason.starts_with("hold test failed on base wall")
            && reason.ends_with("the old support still holds"),
        "{reason}"
    );
    let status = &weak["status"];
    assert_eq!(
        status["latched"],
        serde_json::json!([true, false]),
        "{status}"
    );
    assert_eq!(status["support_end"], 0, "{status}");
    assert_eq!(status["support_base"], "floor", "{status}");
    let health = &status["latch_health"][1];
    assert_eq!(health["base"], "wall", "{health}");
    assert_eq!(health["hold_test"]["result"], "failed", "{health}");
    assert!(
        health["time_to_latch_s"].as_f64().unwrap() > 0.0,
        "{health}"
    );
    assert!(
        health["hold_test"]["force_n"].as_f64().unwrap() > 0.0,
        "{health}"
    );
    assert_support_kept(&t);
    assert_trend(&summary, "failed");
    // End 1 did latch (the sensor confirmed) before the test tore it.
    assert!(
        (0..t.len()).any(|i| t.get(i, "latched1") > 0.5),
        "end 1 never latched: the test proved nothing"
    );

    let (strong, t, summary) = step_wall("holdstrong", &["--backend", "physics"]);
    assert_trend(&summary, "passed");
    println!("full-strength magnet: {}", strong["reason"]);
    assert_eq!(strong["outcome"], "succeeded", "{strong}");
    let health = &strong["status"]["latch_health"][1];
    println!("full-strength magnet, latch health: {health}");
    assert_eq!(health["hold_test"]["result"], "passed", "{health}");
    let pull = health["hold_test"]["pull_m"].as_f64().unwrap();
    let force = health["hold_test"]["force_n"].as_f64().unwrap();
    assert!(pull > 0.0 && force > 0.0, "{health}");
    assert!(
        force <= 0.5 * 300.0 + 50.0,
        "the pull stays near half the rating: {health}"
    );
    let last = t.len() - 1;
    assert!(t.get(last, "latched0") > 0.5 && t.get(last, "latched1") > 0.5);
    assert!((0..t.len()).all(|i| t.get(i, "latched0") > 0.5 || t.get(i, "latched1") > 0.5));
}
