//! The two-step walk as three processes (a backend, armd, armctl) over
//! iceoryx2, written once and run on each backend, as a conformance test is:
//! `tests/tests/three_process_walk.rs` runs it on armsim,
//! `tests/tests/hw_stub_walk.rs` on armhw.
use crate::walk_invariants::assert_walk_invariants;
use crate::{latest_run, text, Station, Telemetry};
use inchworm_kinematics::{ArmModel, World};
use std::path::Path;
use std::time::Duration;

/// The backend process a walk runs on: its binary and its arguments
/// (`--instance` is added).
#[derive(Debug, Clone, Copy)]
pub struct Backend<'a> {
    pub binary: &'a Path,
    pub args: &'a [&'a str],
}

/// On `backend` with armd on the default arm and world: armd answers idle with
/// end 0 latched; `armctl walk` onto the second then the third base succeeds;
/// the status then shows end 0 on the third base, end 1 on the second and the
/// goal succeeded; armd exits 0 on SIGTERM and its run folder holds
/// telemetry.csv, every row of which keeps the walk's invariants (two latches,
/// one unlatch), as many rows as summary.json says were written.
pub fn walks_two_steps_under_armd(test: &str, backend: Backend<'_>) {
    let out = tempfile::tempdir().unwrap();
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let mut station =
        Station::with_backend(test, backend.binary, backend.args, "default", out.path());
    let name = backend.binary.display();
    let before = station.status();
    assert_eq!(before["phase"], "idle");
    assert_eq!(before["latched"], serde_json::json!([true, false]));

    let walk = station.armctl(
        &["walk", &world.bases[1].name, &world.bases[2].name, "--json"],
        Duration::from_secs(180),
    );
    assert!(
        walk.status.success(),
        "walk on {name} failed\nstdout:\n{}\nstderr:\n{}",
        text(&walk.stdout),
        text(&walk.stderr)
    );
    let result: serde_json::Value = serde_json::from_slice(&walk.stdout).unwrap();
    assert_eq!(result["outcome"], "succeeded");

    let after = station.status();
    assert_eq!(after["support_base"], world.bases[2].name.as_str());
    assert_eq!(after["latched_base"][1], world.bases[1].name.as_str());
    assert_eq!(after["last_goal"]["outcome"], "succeeded");

    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "armd exit {exit:?} on {name}: {stderr}");
    let run = latest_run(out.path());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap())
            .expect("summary.json is JSON");
    let rate_hz = summary["rate_hz"].as_f64().expect("summary.json rate_hz");
    let telemetry = Telemetry::read(&run.join("telemetry.csv"));
    assert_eq!(
        Some(telemetry.len() as u64),
        summary["telemetry_rows"].as_u64(),
        "telemetry.csv holds the rows summary.json counts"
    );
    let counts = assert_walk_invariants(&telemetry, &model, &world, rate_hz);
    assert_eq!(counts.latches, 2, "two steps latch twice on {name}");
    assert_eq!(
        counts.unlatches, 1,
        "the second step releases end 0 once on {name}"
    );
}
