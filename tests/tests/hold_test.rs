//! The hold test of a new latch, over the real binaries on the physics backend: end 1's
//! magnet made weak (`armsim --inject weak-magnet:end=1`, a twentieth of the rating),
//! the first step of the default walk latches end 1 on the wall, the daemon's pull on
//! the new latch tears it, and the goal ends `aborted` with `hold-test-failed` before
//! the support swap: end 0 still latched on the floor, its magnet never off, and at no
//! row of the telemetry both ends free. The same step with a magnet of full strength
//! passes the test and succeeds.
//!
//! The same on the hardware stub (`armhw`), whose magnet controllers sense the coil
//! current: a worn magnet (`--inject weak-magnet:end=1`) tears under the pull, and a
//! coil that settles below its holding current (`--inject weak-coil:end=1`, 600 of
//! 1500 mA) grips but fails the test's current check before the pull can tear it.
use inchworm_tests::{armhw, armsim, latest_run, text, Station, Telemetry};
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(180);

fn step_wall(test: &str, backend_args: &[&str]) -> (Value, Telemetry, Value) {
    step_wall_on(test, armsim(), backend_args)
}

fn step_wall_on(test: &str, backend: &Path, backend_args: &[&str]) -> (Value, Telemetry, Value) {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::with_backend(test, backend, backend_args, "default", out.path());
    let step = station.armctl(&["step", "wall", "--json"], LONG);
    let said = format!(
        "stdout:\n{}\nstderr:\n{}",
        text(&step.stdout),
        text(&step.stderr)
    );
    let mut answer: Value = serde_json::from_slice(&step.stdout)
        .unwrap_or_else(|e| panic!("armctl step printed no JSON ({e}): {said}"));
    // The status once a failed test's new magnet has had its release time.
    std::thread::sleep(Duration::from_millis(300));
    let status = station.armctl(&["status", "--json"], LONG);
    answer["status_after"] = serde_json::from_slice(&status.stdout).unwrap_or_else(|e| {
        panic!(
            "armctl status printed no JSON ({e}): {}",
            text(&status.stdout)
        )
    });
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

/// The answer of a step whose hold test failed as `result` says: aborted, the old
/// support kept, end 1's latch health naming the wall and the result.
fn assert_hold_failed(answer: &Value, result: &str) -> Value {
    assert_eq!(answer["outcome"], "aborted", "{answer}");
    assert_eq!(answer["cause"], "hold-test-failed", "{answer}");
    let reason = answer["reason"].as_str().unwrap();
    assert!(
        reason.starts_with("hold test failed on base wall")
            && reason.ends_with("the old support still holds"),
        "{reason}"
    );
    let status = &answer["status_after"];
    assert_eq!(
        status["latched"],
        serde_json::json!([true, false]),
        "{status}"
    );
    assert_eq!(
        status["fault"],
        Value::Null,
        "the arm is held: no fault: {status}"
    );
    assert_eq!(status["support_end"], 0, "{status}");
    assert_eq!(status["support_base"], "floor", "{status}");
    let health = answer["status"]["latch_health"][1].clone();
    assert_eq!(health["base"], "wall", "{health}");
    assert_eq!(health["hold_test"]["result"], result, "{health}");
    health
}

/// End 1 did latch (the sensor confirmed) before the test failed it.
fn assert_end1_latched_once(t: &Telemetry) {
    assert!(
        (0..t.len()).any(|i| t.get(i, "latched1") > 0.5),
        "end 1 never latched: the test proved nothing"
    );
}

#[test]
fn on_the_hardware_stub_a_worn_magnet_tears_and_a_weak_coil_fails_the_current_check() {
    let (worn, t, summary) =
        step_wall_on("holdhwworn", armhw(), &["--inject", "weak-magnet:end=1"]);
    println!("stub, worn magnet: {worn}");
    let health = assert_hold_failed(&worn, "failed");
    assert!(
        health["coil_current_ma"].as_f64().unwrap() >= 750.0,
        "a worn magnet has its full current: {health}"
    );
    assert_support_kept(&t);
    assert_end1_latched_once(&t);
    assert_trend(&summary, "failed");

    let (weak, t, summary) = step_wall_on("holdhwcoil", armhw(), &["--inject", "weak-coil:end=1"]);
    println!("stub, weak coil: {weak}");
    let health = assert_hold_failed(&weak, "coil-low");
    let coil = health["coil_current_ma"].as_f64().unwrap();
    let lowest = health["hold_test"]["coil_min_ma"].as_f64().unwrap();
    assert!(coil > 0.0 && coil < 750.0 && lowest <= coil, "{health}");
    assert!(
        weak["reason"].as_str().unwrap().contains("below holding"),
        "{weak}"
    );
    let gripping: Vec<usize> = (0..t.len())
        .filter(|&i| t.get(i, "latched1") > 0.5)
        .collect();
    assert!(
        gripping.iter().all(|&i| t.get(i, "coil_ma1") < 750.0),
        "the weak coil's rows show its current below holding"
    );
    assert!(
        (0..t.len()).all(|i| t.get(i, "hold_pull_m") == 0.0),
        "the weak coil failed before any pull"
    );
    assert_support_kept(&t);
    assert_end1_latched_once(&t);
    assert_trend(&summary, "failed");

    let (healthy, t, summary) = step_wall_on("holdhwok", armhw(), &[]);
    assert_eq!(healthy["outcome"], "succeeded", "{healthy}");
    let health = &healthy["status"]["latch_health"][1];
    println!("stub, healthy magnet: {health}");
    assert_eq!(health["hold_test"]["result"], "passed", "{health}");
    assert!(
        health["hold_test"]["coil_min_ma"].as_f64().unwrap() >= 750.0,
        "{health}"
    );
    assert!(
        health["hold_test"]["pull_m"].as_f64().unwrap() > 0.003,
        "{health}"
    );
    assert_trend(&summary, "passed");
    let row = summary["latch_trend"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["end"] == 1)
        .cloned()
        .unwrap();
    assert!(
        row["coil_current_ma_min"].as_f64().unwrap() >= 750.0,
        "{row}"
    );
    // The telemetry rows carry the test's pull and the coil current tick by tick.
    let testing: Vec<usize> = (0..t.len())
        .filter(|&i| t.get(i, "hold_pull_m") > 0.0)
        .collect();
    assert!(!testing.is_empty(), "no row shows the hold test's pull");
    let peak = testing
        .iter()
        .map(|&i| t.get(i, "hold_pull_m"))
        .fold(0.0, f64::max);
    assert!((peak - 0.004).abs() < 1e-4, "peak pull {peak} m");
    for &i in &testing {
        assert!(
            t.get(i, "coil_ma1") >= 750.0,
            "row {i}: coil {}",
            t.get(i, "coil_ma1")
        );
        assert!(
            t.get(i, "latched0") > 0.5 && t.get(i, "latched1") > 0.5,
            "row {i}"
        );
    }
    let last = t.len() - 1;
    assert!(t.get(last, "latched0") > 0.5 && t.get(last, "latched1") > 0.5);
}

#[test]
fn a_weak_magnet_fails_its_hold_test_and_the_support_is_never_released() {
    let (weak, t, summary) = step_wall(
        "holdweak",
        &["--backend", "physics", "--inject", "weak-magnet:end=1"],
    );
    println!("weak magnet: {weak}");
    let health = assert_hold_failed(&weak, "failed");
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
    assert_end1_latched_once(&t);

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
