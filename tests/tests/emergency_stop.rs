//! The emergency stop over the real binaries (armd, a backend, armctl, iceoryx2):
//! `armctl estop` mid-step and idle, the hardware stub's own estop input, and the
//! physics backend's brakes. Each run's telemetry is held to the walk's invariants on
//! every row (never both ends free, no setpoint step beyond the velocity limit) and to
//! the stop's: a magnet on exactly where a latch is, the brakes commanded only at rest.
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::{PhaseCode, Status};
use inchworm_tests::estop::{estop_when, release_and_reset};
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{
    armhw, armsim, assert_refused_saying, default_presets, latest_run, stdout_json, text, Station,
    Telemetry,
};
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);
const SHORT: Duration = Duration::from_secs(20);
/// More braked rows than this in every run's telemetry ([`check_telemetry`]).
const BRAKED_ROWS: u64 = 100;

/// The emergency stop the moment the status shows `phase` on step `steps_done` of a
/// running goal.
fn estop_in(instance: &str, phase: PhaseCode, steps_done: u8) -> Status {
    estop_when(
        instance,
        LONG,
        &format!("{phase:?} on step {}", steps_done + 1),
        |s| s.phase() == Ok(phase) && s.steps_done == steps_done && s.goal_active != 0,
    )
}

/// Waits for the brakes, then holds them for twice [`BRAKED_ROWS`] ticks (a test that
/// releases at once would leave the telemetry check as few rows as its own commands take)
/// and returns the last status, still braked.
fn hold_braked(station: &Station) -> Value {
    let braked = station.wait_status(SHORT, |s| s["estop"]["state"] == "braked");
    let from = braked["tick"].as_u64().unwrap();
    station.wait_status(SHORT, |s| {
        assert_eq!(
            s["estop"]["state"], "braked",
            "released before the hold ended: {s}"
        );
        s["tick"].as_u64().unwrap() >= from + 2 * BRAKED_ROWS
    })
}

/// A station of one test: `backend` with `backend_args` under armd on the default world,
/// writing into a folder of its own, and the presets its telemetry is held to.
struct StopRun {
    out: tempfile::TempDir,
    model: ArmModel,
    world: World,
    station: Station,
}

impl StopRun {
    fn start(test: &str, backend: &Path, backend_args: &[&str]) -> StopRun {
        let out = tempfile::tempdir().unwrap();
        let (model, world) = default_presets();
        let station = Station::with_backend(test, backend, backend_args, "default", out.path());
        StopRun {
            out,
            model,
            world,
            station,
        }
    }

    /// `armctl walk BASES --no-wait`, which must be taken.
    fn walk(&self, bases: &[&str]) {
        let args = [&["walk"], bases, &["--no-wait"]].concat();
        let walk = self.station.armctl(&args, LONG);
        assert!(walk.status.success(), "{}", text(&walk.stderr));
    }

    /// Ends armd, which must exit cleanly, and holds the run's telemetry to
    /// [`check_telemetry`]: armd's stderr and the phase the stop came in.
    fn finish(mut self) -> (String, u8) {
        let (exit, stderr) = self.station.terminate_daemon();
        assert!(exit.success(), "{stderr}");
        let phase = check_telemetry(self.out.path(), &self.model, &self.world);
        (stderr, phase)
    }
}

/// Every row of a run's telemetry: the walk's invariants, and during the stop a magnet
/// on exactly where the backend reports a latch (from the row after the stop's first),
/// the setpoint standing while the brakes are commanded. Returns the phase the stop
/// came in.
fn check_telemetry(out: &Path, model: &ArmModel, world: &World) -> u8 {
    let t = Telemetry::read(&latest_run(out).join("telemetry.csv"));
    assert_walk_invariants(&t, model, world, 1000.0);
    let first = (0..t.len())
        .find(|&i| t.get(i, "estop") > 0.5)
        .expect("a row of the stop");
    let mut braked_rows = 0;
    for i in first + 1..t.len() {
        if t.get(i, "estop") < 0.5 {
            continue;
        }
        for e in 0..2 {
            assert_eq!(
                t.get(i, &format!("magnet{e}")) > 0.5,
                t.get(i, &format!("latched{e}")) > 0.5,
                "row {i}: during the stop end {e}'s magnet is on exactly where it is latched"
            );
        }
        // From the second braked row (the first follows the last tick of the stop).
        if t.get(i, "brakes") > 0.5 && t.get(i - 1, "brakes") > 0.5 {
            braked_rows += 1;
            for j in 1..=7 {
                let col = format!("q_set_{j}");
                assert_eq!(
                    t.get(i, &col),
                    t.get(i - 1, &col),
                    "row {i}: braked, the setpoint of joint {j} stands"
                );
            }
        }
    }
    assert!(
        braked_rows > BRAKED_ROWS,
        "braked for {braked_rows} rows only"
    );
    // The row before the stop's first says the phase it came in (that row is already
    // `stopping`).
    t.get(first - 1, "phase") as u8
}

#[test]
fn armctl_estop_mid_step_brakes_refuses_goals_and_waits_for_release_and_reset() {
    let run = StopRun::start("estop", armsim(), &["--world", "default"]);
    run.walk(&["wall", "ceiling"]);
    let station = &run.station;

    // In the second step's transfer: end 0 has let go of the floor, end 1 holds the wall.
    let seen = estop_in(&station.instance, PhaseCode::Transfer, 1);
    assert_eq!(seen.latched, [0, 1]);
    // armctl estop waits for the brakes (a second press changes nothing).
    let estop = station.armctl(&["estop"], SHORT);
    assert!(
        estop.status.success(),
        "{}{}",
        text(&estop.stdout),
        text(&estop.stderr)
    );
    assert!(text(&estop.stdout).contains("at rest and braked"));
    let s = station.status();
    assert_eq!(s["estop"]["state"], "braked", "{s:#}");
    assert_eq!(s["estop"]["source"], "armctl estop");
    assert_eq!(
        s["estop"]["brakes_engaged"], true,
        "the backend reports its brakes"
    );
    assert_eq!(
        s["magnet_on"], s["latched"],
        "a magnet on exactly where a latch is"
    );
    assert_eq!(s["latched"], serde_json::json!([false, true]));
    assert_eq!(s["last_goal"]["outcome"], "aborted");
    assert!(
        s["last_goal"]["reason"]
            .as_str()
            .unwrap()
            .starts_with("emergency stop (armctl estop)"),
        "{s:#}"
    );
    let said = text(&station.armctl(&["status"], SHORT).stdout);
    assert!(
        said.contains("EMERGENCY STOP braked (from armctl estop)"),
        "{said}"
    );

    // Goals are refused, and a reset before the release.
    let step = station.armctl(&["step", "ceiling"], LONG);
    assert!(!step.status.success());
    assert!(
        text(&step.stderr).contains("emergency stop"),
        "{}",
        text(&step.stderr)
    );
    let early = station.armctl(&["reset"], SHORT);
    assert_refused_saying(&early, "`armctl estop --release` first");

    let release = station.armctl(&["estop", "--release"], SHORT);
    assert!(release.status.success(), "{}", text(&release.stdout));
    let s = station.status();
    assert_eq!(s["estop"]["state"], "released");
    assert_eq!(s["estop"]["brakes_engaged"], true, "released, still braked");
    let step = station.armctl(&["step", "ceiling"], LONG);
    assert!(!step.status.success(), "still refused before the reset");

    let reset = station.armctl(&["reset", "--json"], SHORT);
    assert!(reset.status.success(), "{}", text(&reset.stdout));
    assert_eq!(stdout_json(&reset)["estop_cleared"], true);
    let s = station.status();
    assert_eq!(s["estop"]["state"], "clear");
    assert_eq!(s["estop"]["brakes_engaged"], false);

    // The next step plans from where the arm stopped, mid-air.
    station.step_succeeds("ceiling", LONG);
    let (stderr, phase) = run.finish();
    assert!(
        stderr.contains("armd: emergency stop (armctl estop): braked"),
        "{stderr}"
    );
    assert_eq!(phase, PhaseCode::Transfer as u8);
}

#[test]
fn the_stop_in_double_support_keeps_both_magnets_on() {
    let run = StopRun::start("estopds", armsim(), &["--world", "default"]);
    run.walk(&["wall"]);
    let station = &run.station;
    estop_in(&station.instance, PhaseCode::DoubleSupport, 0);
    let s = hold_braked(station);
    assert_eq!(s["latched"], serde_json::json!([true, true]), "{s:#}");
    assert_eq!(s["magnet_on"], serde_json::json!([true, true]));
    release_and_reset(station, SHORT);
    let s = station.status();
    assert_eq!(s["estop"]["state"], "clear");
    // Standing on both bases: the next step plans from there (end 1 leaves the wall).
    station.step_succeeds("ceiling", LONG);
    let (_, phase) = run.finish();
    assert_eq!(phase, PhaseCode::DoubleSupport as u8);
}

#[test]
fn the_hardware_stubs_estop_input_stops_brakes_and_disables_the_drives() {
    // Pressed 4 s of bus time after armhw starts, let go 5 s later.
    let run = StopRun::start("estophw", armhw(), &["--inject", "estop:at=4,for=5"]);
    let station = &run.station;
    let _ = station.armctl(&["walk", "wall", "ceiling", "--no-wait"], LONG);
    let s = station.wait_status(LONG, |s| {
        s["estop"]["state"] == "braked" && s["estop"]["input_pressed"] == true
    });
    assert_eq!(s["estop"]["source"], "the backend's emergency-stop input");
    assert_eq!(s["estop"]["brakes_engaged"], true);
    for d in s["drives"].as_array().expect("drives") {
        assert_eq!(d["state"], "switch on disabled", "{s:#}");
    }
    assert_eq!(s["magnet_on"], s["latched"]);
    // A goal that ran ended naming the input; one sent now is refused.
    if s["last_goal"]["outcome"] != "none" {
        let reason = s["last_goal"]["reason"].as_str().unwrap();
        assert!(
            reason.starts_with("emergency stop (the backend's emergency-stop input)"),
            "{s:#}"
        );
    }
    let step = station.armctl(&["step", "wall"], LONG);
    assert!(!step.status.success());
    assert!(text(&step.stderr).contains("emergency stop"));
    // The release is refused while the input is pressed.
    let release = station.armctl(&["estop", "--release"], SHORT);
    assert_refused_saying(&release, "input is still pressed");
    station.wait_status(LONG, |s| s["estop"]["input_pressed"] == false);
    release_and_reset(station, SHORT);
    let s = station.wait_status(SHORT, |s| {
        s["drives"]
            .as_array()
            .is_some_and(|d| d.iter().all(|d| d["state"] == "operation enabled"))
    });
    assert_eq!(s["estop"]["brakes_engaged"], false);
    let free = if s["latched"][1] == true {
        "ceiling"
    } else {
        "wall"
    };
    station.step_succeeds(free, LONG);
    run.finish();
}

#[test]
fn on_the_physics_backend_the_brakes_hold_the_stopped_arm() {
    let run = StopRun::start("estopphys", armsim(), &["--backend", "physics"]);
    run.walk(&["wall"]);
    let station = &run.station;
    estop_in(&station.instance, PhaseCode::Transfer, 0);
    let braked = station.wait_status(SHORT, |s| {
        s["estop"]["state"] == "braked" && s["estop"]["brakes_engaged"] == true
    });
    std::thread::sleep(Duration::from_secs(1));
    let later = station.status();
    let q = |s: &Value| -> Vec<f64> {
        s["q_measured"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let drift = q(&braked)
        .iter()
        .zip(q(&later))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 2e-3, "braked, the arm moved {drift} rad in 1 s");
    release_and_reset(station, SHORT);
    station.step_succeeds("wall", LONG);
    run.finish();
}
