//! Issue 8, part 3: after a restart of either side, the daemon holds where the arm is and
//! takes the arm's state from the backend; it never commands a jump.
use inchworm_tests::fault_checks::{assert_refused_for_fault, default_station};
use inchworm_tests::{text, tracking_gap, wait_for_daemon, Station};
use std::time::Duration;

fn step(station: &Station, base: &str) {
    let out = station.armctl(&["step", base], Duration::from_secs(180));
    assert!(
        out.status.success(),
        "step {base}: {}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
}

#[test]
fn a_restarted_backend_is_held_at_its_measured_state_and_a_latch_mismatch_waits_for_reset() {
    let (_dir, mut station) = default_station("sim_restart");
    step(&station, "wall");
    let before = station.status();
    let incarnation = before["backend"]["incarnation"].clone();

    drop(station.armsim.take());
    station.armsim = Some(station.spawn_armsim()); // comes up at the world's start
    let after = station.wait_status(Duration::from_secs(30), |s| {
        s["backend"]["alive"] == true && s["backend"]["incarnation"] != incarnation
    });
    // No chase: the setpoint is the measured state.
    let settled = station.wait_status(Duration::from_secs(10), |s| s["fault"].is_object());
    assert!(tracking_gap(&settled) < 1e-9, "{settled}");
    assert_eq!(settled["fault"]["kind"], "latch mismatch", "{after}");
    let detail = settled["fault"]["detail"].as_str().unwrap();
    assert!(
        detail.contains("backend restarted") && detail.contains("end 1 wall"),
        "{detail}"
    );
    // The backend's latches are adopted: end 0 on the floor, end 1 free.
    assert_eq!(settled["latched_base"], serde_json::json!(["floor", null]));

    assert_refused_for_fault(&station, "wall", "latch mismatch");
    let reset = station.armctl(&["reset"], Duration::from_secs(20));
    assert!(reset.status.success(), "{}", text(&reset.stdout));
    station.wait_status(Duration::from_secs(10), |s| s["fault"].is_null());
    step(&station, "wall");
}

#[test]
fn a_restarted_daemon_adopts_the_arm_from_the_backend() {
    let (dir, mut station) = default_station("armd_restart");
    step(&station, "wall");
    let before = station.status();

    drop(station.armd.take()); // SIGKILL: no clean shutdown
    station.armd = Some(station.spawn_armd(&dir.path().join("out2")));
    wait_for_daemon(&station.instance, Duration::from_secs(60));
    let adopted = station.status();
    assert_eq!(adopted["latched_base"], before["latched_base"], "{adopted}");
    assert!(adopted["fault"].is_null(), "{adopted}");
    assert!(tracking_gap(&adopted) < 1e-9, "{adopted}");
    let moved = adopted["q_commanded"]
        .as_array()
        .unwrap()
        .iter()
        .zip(before["q_measured"].as_array().unwrap())
        .map(|(a, b)| (a.as_f64().unwrap() - b.as_f64().unwrap()).abs())
        .fold(0.0, f64::max);
    assert!(
        moved < 1e-6,
        "the arm did not move across the restart: {moved}"
    );
    // And it walks on from there.
    step(&station, "ceiling");
}

/// Stopped mid-step, the arm stands on one end away from the world's start: the roll of
/// that end about its base axis is not in the joints, and the restarted daemon takes it
/// from the stance record its predecessor kept with this backend. Without the record it
/// refuses to start, saying so.
#[test]
fn a_restarted_daemon_takes_back_an_arm_standing_on_one_end() {
    let (dir, mut station) = default_station("one_end");
    step(&station, "wall");
    // Towards the ceiling, stopped while it swings on end 1 alone.
    let goal = inchworm_tests::Running::spawn(
        "armctl step",
        inchworm_tests::armctl(),
        &["step", "ceiling", "--instance", &station.instance],
    );
    station.wait_status(Duration::from_secs(60), |s| s["phase"] == "transfer");
    let stop = station.armctl(&["stop"], Duration::from_secs(20));
    assert!(stop.status.success(), "{}", text(&stop.stderr));
    let _ = goal.wait_with_output(Duration::from_secs(60));
    let before = station.wait_status(Duration::from_secs(30), |s| {
        s["goal"]["active"] == false && s["phase"] == "idle"
    });
    assert_eq!(
        before["latched_base"],
        serde_json::json!([null, "wall"]),
        "{before}"
    );

    // Without the record: refused, naming what is missing.
    let record =
        inchworm_protocol::default_location().join(format!("{}.stance.json", station.instance));
    let kept = std::fs::read(&record).expect("the daemon keeps a stance record");
    drop(station.armd.take()); // SIGKILL
    std::fs::remove_file(&record).unwrap();
    let refused = station.spawn_armd(&dir.path().join("out2"));
    let (code, _out, err) = refused.wait_with_output(Duration::from_secs(60));
    assert!(!code.success());
    assert!(
        err.contains("only end 1 is latched") && err.contains("stance record"),
        "{err}"
    );

    // With it: adopted where it stands, no motion, and it walks on.
    std::fs::write(&record, kept).unwrap();
    station.armd = Some(station.spawn_armd(&dir.path().join("out3")));
    wait_for_daemon(&station.instance, Duration::from_secs(60));
    let adopted = station.status();
    assert_eq!(adopted["latched_base"], before["latched_base"], "{adopted}");
    assert!(adopted["fault"].is_null(), "{adopted}");
    assert!(tracking_gap(&adopted) < 1e-9, "{adopted}");
    step(&station, "ceiling");
}
