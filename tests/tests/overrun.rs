//! A stalled loop: the overrun is counted, the missed deadlines are skipped
//! (not replayed in a burst), and no setpoint steps beyond a velocity limit.
use inchworm_kinematics::{ArmModel, World};
use inchworm_tests::{latest_run, text, Station, Telemetry};
use std::time::Duration;

#[test]
fn a_stall_is_counted_skipped_and_never_makes_a_setpoint_jump() {
    let dir = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let model = ArmModel::preset("default").unwrap();
    let out = dir.path().join("out");
    let mut station = Station::start("overrun", "default", "default", &out);
    let go = station.armctl(
        &["step", &world.bases[1].name, "--no-wait"],
        Duration::from_secs(60),
    );
    assert!(go.status.success(), "{}", text(&go.stderr));
    std::thread::sleep(Duration::from_millis(800));

    // Stall the whole daemon for 200 ms from outside: a host preemption, made on purpose.
    let pid = station.armd.as_ref().unwrap().pid();
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(200));
    unsafe { libc::kill(pid, libc::SIGCONT) };
    std::thread::sleep(Duration::from_millis(500));

    let (status, stderr) = station.terminate_daemon();
    assert!(status.success(), "armd exit {status:?}: {stderr}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(latest_run(&out).join("summary.json")).unwrap(),
    )
    .unwrap();
    let missed = summary["missed_deadlines"].as_u64().unwrap();
    assert!(
        missed >= 150,
        "a 200 ms stall at 1 kHz misses about 200 deadlines; counted {missed}"
    );
    assert!(summary["late_wakes"].as_u64().unwrap() >= 1);

    let t = Telemetry::read(&latest_run(&out).join("telemetry.csv"));
    let period_ns = 1e6;
    let stall_row = (1..t.len())
        .max_by_key(|&i| (t.get(i, "wall_ns") - t.get(i - 1, "wall_ns")) as u64)
        .expect("rows");
    let gap = t.get(stall_row, "wall_ns") - t.get(stall_row - 1, "wall_ns");
    assert!(
        gap >= 150.0 * period_ns,
        "no stall found in the telemetry (largest gap {gap} ns)"
    );
    // After the stall the loop runs at its rate again: in the next 20 ms there are
    // about 20 ticks, not the 200 a replay would fire back to back.
    let resumed = t.get(stall_row, "wall_ns");
    let burst = (stall_row..t.len())
        .take_while(|&i| t.get(i, "wall_ns") < resumed + 20.0 * period_ns)
        .count();
    assert!(
        burst <= 25,
        "{burst} ticks within 20 ms after the stall: missed deadlines were replayed"
    );
    // The trajectory clock advanced one period per tick: no setpoint jumped across the stall.
    for j in 1..=7 {
        let col = format!("q_set_{j}");
        for i in 1..t.len() {
            let step = (t.get(i, &col) - t.get(i - 1, &col)).abs();
            assert!(
                step <= model.limits[j - 1].max_velocity * 1e-3 * (1.0 + 1e-6) + 1e-12,
                "row {i}: joint {j} stepped {step}"
            );
        }
    }
}
