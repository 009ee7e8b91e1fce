//! SIGTERM during a step: decelerate to a hold, write histograms and telemetry, exit 0.
use inchworm_kinematics::{ArmModel, World};
use inchworm_tests::{assert_histogram_files, latest_run, text, Station, Telemetry};
use std::time::Duration;

#[test]
fn sigterm_during_a_step_holds_writes_the_records_and_exits_zero() {
    let dir = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let model = ArmModel::preset("default").unwrap();
    let out = dir.path().join("out");
    let mut station = Station::start("sigterm", "default", "default", &out);
    let go = station.armctl(
        &["step", &world.bases[1].name, "--no-wait"],
        Duration::from_secs(60),
    );
    assert!(go.status.success(), "{}", text(&go.stderr));
    // Let the arm get moving.
    let start = std::time::Instant::now();
    loop {
        let s = station.status();
        if s["phase"] == "transfer" || start.elapsed() > Duration::from_secs(30) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let (status, stderr) = station.terminate_daemon();
    assert!(status.success(), "armd exit {status:?}: {stderr}");
    assert_histogram_files(&latest_run(&out));
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(latest_run(&out).join("summary.json")).unwrap(),
    )
    .unwrap();
    assert!(summary["ticks"].as_u64().unwrap() > 0);

    // The arm came to rest without a velocity jump: the last rows hold still,
    // and no tick stepped a joint beyond its velocity limit.
    let t = Telemetry::read(&latest_run(&out).join("telemetry.csv"));
    assert!(t.len() > 10);
    let last = t.len() - 1;
    let dt = 1e-3;
    for j in 1..=7 {
        let col = format!("q_set_{j}");
        assert!(
            (t.get(last, &col) - t.get(last - 1, &col)).abs() < 1e-9,
            "joint {j} still moving at exit"
        );
        for i in 1..t.len() {
            let step = (t.get(i, &col) - t.get(i - 1, &col)).abs();
            assert!(
                step <= model.limits[j - 1].max_velocity * dt * (1.0 + 1e-6) + 1e-12,
                "row {i}: joint {j} stepped {step}"
            );
        }
    }
    assert!(stderr.contains("missed deadlines"), "{stderr}");
}
