//! Issue 21: a stalled backend must not tear the support latch. armsim (physics) is
//! stopped with SIGSTOP mid-transfer for 0.3 s, 0.8 s and 2 s, then continued. The
//! daemon's trajectory held while feedback was late (it never ran on to the loss bound)
//! and the backend approaches whatever it is sent from where the arm is, so the support
//! latch holds, no telemetry row is on zero latches, and the outcome agrees with the
//! telemetry: a short stall only delays the step; one past the loss bound aborts it,
//! "backend lost", with the arm still on its support.
use inchworm_tests::{armsim, latest_run, text, Station, Telemetry};
use std::time::Duration;

#[test]
fn a_stall_of_0_3_s_delays_the_step_and_the_support_holds() {
    stall_mid_transfer(300);
}

#[test]
fn a_stall_of_0_8_s_aborts_the_step_as_backend_lost_with_the_support_latched() {
    stall_mid_transfer(800);
}

#[test]
fn a_stall_of_2_s_aborts_the_step_as_backend_lost_with_the_support_latched() {
    stall_mid_transfer(2_000);
}

fn stall_mid_transfer(stall_ms: u64) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut station = Station::with_backend(
        &format!("stall{stall_ms}"),
        armsim(),
        &["--backend", "physics", "--world", "default"],
        "default",
        &out,
    );
    // A loaded machine can starve the physics backend past the loss bound before the
    // stall (the goal is then rejected, `backend lost`): wait for it, and send again.
    for attempt in 1.. {
        station.wait_status(Duration::from_secs(60), |s| {
            s["backend"]["alive"] == true && s["fault"].is_null()
        });
        let accepted = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(30));
        assert!(accepted.status.success(), "{}", text(&accepted.stderr));
        let moving = station.wait_status(Duration::from_secs(60), |s| {
            let far = s["goal"]["step_progress"].as_f64().unwrap_or(0.0) > 0.3;
            (s["phase"] == "transfer" && far) || s["last_goal"]["outcome"] == "rejected"
        });
        if moving["phase"] == "transfer" {
            break;
        }
        // Refused while the backend was not yet seen alive after the last run's stall.
        assert!(
            matches!(
                moving["last_goal"]["cause"].as_str(),
                Some("fault-active" | "backend-not-running")
            ) && attempt < 5,
            "{moving}"
        );
    }
    let backend = station.armsim.as_ref().expect("armsim runs");
    backend.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(stall_ms));
    backend.signal(libc::SIGCONT);

    let after = station.wait_status(Duration::from_secs(120), |s| {
        s["goal"]["active"] == false && s["last_goal"]["outcome"] != "none"
    });
    let outcome = after["last_goal"]["outcome"].as_str().unwrap().to_string();
    let reason = after["last_goal"]["reason"].as_str().unwrap().to_string();
    let cause = after["last_goal"]["cause"].as_str().unwrap().to_string();
    assert_ne!(cause, "latch-dropped", "{stall_ms} ms: {reason}");
    assert_ne!(cause, "backend-fault", "{stall_ms} ms: {reason}");
    if stall_ms < 500 {
        assert_eq!(outcome, "succeeded", "{stall_ms} ms: {reason}");
        assert_eq!(cause, "none", "{stall_ms} ms: {reason}");
    } else {
        assert_eq!(outcome, "aborted", "{stall_ms} ms: {after}");
        assert_eq!(cause, "backend-lost", "{stall_ms} ms: {reason}");
    }
    // The backend answers again; the arm is on its support end, no fault left.
    let settled = station.wait_status(Duration::from_secs(30), |s| {
        s["backend"]["alive"] == true && s["fault"].is_null()
    });
    assert_eq!(settled["latched"][0], true, "{stall_ms} ms: {settled}");

    let (code, err) = station.terminate_daemon();
    assert!(code.success(), "{err}");
    let t = Telemetry::read(&latest_run(&out).join("telemetry.csv"));
    assert!(t.len() > 1000, "only {} rows", t.len());
    for i in 0..t.len() {
        let latched = [t.get(i, "latched0") > 0.5, t.get(i, "latched1") > 0.5];
        assert!(
            latched[0],
            "{stall_ms} ms: row {i}: the support end 0 is not latched"
        );
    }
    let last = t.len() - 1;
    let end1_latched = t.get(last, "latched1") > 0.5;
    assert_eq!(
        end1_latched,
        outcome == "succeeded",
        "{stall_ms} ms: the telemetry's end 1 agrees with the outcome `{outcome}`"
    );
}
