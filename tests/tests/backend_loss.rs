//! Issue 8, part 2: a backend killed mid-step. The goal ends `aborted` with the cause, the
//! status says the backend is lost and shows the measured joints apart from the commanded
//! ones, and no goal is accepted until feedback is live again.
use inchworm_tests::fault_checks::{assert_refused_for_fault, default_station};
use inchworm_tests::text;
use std::time::Duration;

#[test]
fn a_goal_cut_short_by_a_lost_backend_ends_aborted_with_that_cause() {
    let (_dir, mut station) = default_station("backend_loss");
    let healthy = station.status();
    assert_eq!(healthy["backend"]["alive"], true, "{healthy}");
    assert!(healthy["fault"].is_null(), "{healthy}");

    let accepted = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(30));
    assert!(accepted.status.success(), "{}", text(&accepted.stderr));
    station.wait_status(Duration::from_secs(30), |s| {
        s["goal"]["active"] == true && s["phase"] != "release"
    });
    drop(station.armsim.take()); // SIGKILL, mid-step

    let after = station.wait_status(Duration::from_secs(30), |s| {
        s["goal"]["active"] == false && s["last_goal"]["outcome"] != "none"
    });
    assert_eq!(after["last_goal"]["outcome"], "aborted", "{after}");
    assert_eq!(after["last_goal"]["cause"], "backend-lost", "{after}");
    let reason = after["last_goal"]["reason"].as_str().unwrap();
    assert!(
        reason.starts_with("backend lost: no feedback for"),
        "{reason}"
    );
    assert_eq!(after["backend"]["alive"], false, "{after}");
    assert!(
        after["backend"]["feedback_age_ms"].as_u64().unwrap() >= 500,
        "{after}"
    );
    assert_eq!(after["fault"]["kind"], "backend lost", "{after}");
    assert!(after["q_measured"].is_array() && after["q_commanded"].is_array());

    assert_refused_for_fault(&station, "wall", "backend lost");

    let shown = station.armctl(&["status"], Duration::from_secs(20));
    let shown = text(&shown.stdout);
    assert!(
        shown.contains("FAULT backend lost") && shown.contains("backend: LOST"),
        "{shown}"
    );
    assert!(
        shown.contains("q measured") && shown.contains("q commanded"),
        "{shown}"
    );
}

#[test]
fn a_stop_by_request_and_a_shutdown_each_say_so() {
    let (_dir, mut station) = default_station("stop_words");
    let accepted = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(30));
    assert!(accepted.status.success(), "{}", text(&accepted.stderr));
    station.wait_status(Duration::from_secs(30), |s| s["phase"] == "transfer");
    assert!(station
        .armctl(&["stop"], Duration::from_secs(20))
        .status
        .success());
    let stopped = station.wait_status(Duration::from_secs(30), |s| s["goal"]["active"] == false);
    assert_eq!(
        stopped["last_goal"]["cause"], "stopped-by-request",
        "{stopped}"
    );
    assert_eq!(
        stopped["last_goal"]["reason"], "stopped by request",
        "{stopped}"
    );

    let accepted = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(30));
    assert!(accepted.status.success(), "{}", text(&accepted.stderr));
    station.wait_status(Duration::from_secs(30), |s| s["phase"] == "transfer");
    let (code, err) = station.terminate_daemon();
    assert!(code.success(), "{err}");
    assert!(
        err.contains("aborted: the daemon is shutting down"),
        "the goal's end names the shutdown: {err}"
    );
}
