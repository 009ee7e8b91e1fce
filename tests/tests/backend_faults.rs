//! Issue 8, part 2: a fault the backend reports in its feedback, and measured joints that
//! stop following the commanded ones, each stop the goal and raise a fault. The backend
//! here is played by the test (`scripted_backend`), so that the fault can be made at will.
use inchworm_kinematics::World;
use inchworm_protocol::FaultCode;
use inchworm_tests::fault_checks::assert_refused_for_fault;
use inchworm_tests::scripted_backend::ScriptedBackend;
use inchworm_tests::{text, wait_for_daemon, Station};
use std::sync::atomic::Ordering;
use std::time::Duration;

fn station_with_scripted_backend(test: &str, out: &std::path::Path) -> (Station, ScriptedBackend) {
    let station = Station::daemon_only(test, out);
    let backend = ScriptedBackend::start(&station.instance, &World::preset("default").unwrap());
    wait_for_daemon(&station.instance, Duration::from_secs(60));
    (station, backend)
}

#[test]
fn a_backend_fault_stops_the_goal_and_is_published() {
    let dir = tempfile::tempdir().unwrap();
    let (station, backend) =
        station_with_scripted_backend("backend_fault", &dir.path().join("out"));
    let accepted = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(30));
    assert!(accepted.status.success(), "{}", text(&accepted.stderr));
    // The first step starts with the transfer (end 1 is free): fault while it runs.
    station.wait_status(Duration::from_secs(30), |s| s["goal"]["active"] == true);
    backend.set_fault(FaultCode::DriveFault);
    let after = station.wait_status(Duration::from_secs(30), |s| s["goal"]["active"] == false);
    assert_eq!(after["last_goal"]["outcome"], "aborted", "{after}");
    assert_eq!(after["last_goal"]["cause"], "backend-fault", "{after}");
    let reason = after["last_goal"]["reason"].as_str().unwrap();
    assert_eq!(reason, "backend fault: drive fault: scripted by the test");
    assert_eq!(after["fault"]["kind"], "backend fault", "{after}");
    assert_refused_for_fault(&station, "wall", "backend fault: drive fault");

    // Healthy again: the fault clears by itself.
    backend.set_fault(FaultCode::None);
    station.wait_status(Duration::from_secs(10), |s| s["fault"].is_null());
}

#[test]
fn joints_that_stop_following_are_a_tracking_error() {
    let dir = tempfile::tempdir().unwrap();
    let (station, backend) = station_with_scripted_backend("tracking", &dir.path().join("out"));
    // Frozen joints: the bound is crossed as soon as the transfer's setpoints move away.
    backend.script.frozen.store(true, Ordering::SeqCst);
    let accepted = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(30));
    assert!(accepted.status.success(), "{}", text(&accepted.stderr));
    let after = station.wait_status(Duration::from_secs(30), |s| {
        s["goal"]["active"] == false && s["last_goal"]["outcome"] != "none"
    });
    assert_eq!(after["last_goal"]["cause"], "tracking-error", "{after}");
    let reason = after["last_goal"]["reason"].as_str().unwrap();
    assert!(reason.starts_with("tracking error: joint"), "{after}");
    assert_eq!(after["fault"]["kind"], "tracking error", "{after}");
    // Held where the arm is: commanded equals measured again.
    assert!(inchworm_tests::tracking_gap(&after) < 1e-9, "{after}");
    // The cause is gone once held; reset acknowledges it.
    let reset = station.armctl(&["reset"], Duration::from_secs(20));
    assert!(reset.status.success(), "{}", text(&reset.stdout));
    station.wait_status(Duration::from_secs(10), |s| s["fault"].is_null());
}
