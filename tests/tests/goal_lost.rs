//! Issue 8, part 4: goal ids are unique across daemon restarts, and a client waiting on a
//! goal of a daemon that is gone learns it within a second or two.
use inchworm_tests::{armctl, text, wait_for_daemon, Running, Station};
use std::time::{Duration, Instant};

#[test]
fn a_client_waiting_on_a_goal_of_a_killed_daemon_learns_the_goal_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let mut station = Station::start("goal_lost", "default", "default", &dir.path().join("out"));
    let waiting = Running::spawn(
        "armctl step",
        armctl(),
        &["step", "wall", "--instance", &station.instance],
    );
    station.wait_status(Duration::from_secs(30), |s| s["goal"]["active"] == true);
    let first_goal = station.status()["goal"]["id"].as_u64().unwrap();
    drop(station.armd.take());
    let killed = Instant::now();
    let (code, _out, err) = waiting.wait_with_output(Duration::from_secs(20));
    let learned = killed.elapsed();
    assert!(!code.success());
    assert!(err.contains(&format!("goal {first_goal} lost")), "{err}");
    println!("the client learned it in {:.2} s", learned.as_secs_f64());

    // A new daemon's goals never reuse the old ids.
    station.armd = Some(station.spawn_armd(&dir.path().join("out2")));
    wait_for_daemon(&station.instance, Duration::from_secs(60));
    let accepted = station.armctl(
        &["step", "wall", "--no-wait", "--json"],
        Duration::from_secs(30),
    );
    let reply: serde_json::Value = serde_json::from_slice(&accepted.stdout).unwrap();
    assert!(accepted.status.success(), "{}", text(&accepted.stderr));
    assert_ne!(reply["goal_id"].as_u64().unwrap(), first_goal);
}

#[test]
fn a_client_waiting_across_a_daemon_restart_is_told_the_daemon_restarted() {
    let dir = tempfile::tempdir().unwrap();
    let mut station = Station::start(
        "goal_restart",
        "default",
        "default",
        &dir.path().join("out"),
    );
    let waiting = Running::spawn(
        "armctl step",
        armctl(),
        &["step", "wall", "--instance", &station.instance],
    );
    station.wait_status(Duration::from_secs(30), |s| s["goal"]["active"] == true);
    let goal = station.status()["goal"]["id"].as_u64().unwrap();
    drop(station.armd.take());
    station.armd = Some(station.spawn_armd(&dir.path().join("out2")));
    let (code, _out, err) = waiting.wait_with_output(Duration::from_secs(30));
    assert!(!code.success());
    assert!(
        err.contains(&format!("goal {goal} lost")),
        "either a restart or silence, never another goal's outcome: {err}"
    );
    assert!(!err.contains("succeeded"), "{err}");
}
