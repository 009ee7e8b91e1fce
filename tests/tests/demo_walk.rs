//! The one-command demo walks two steps, and its telemetry shows that the
//! safety invariants held on every tick.
use inchworm_kinematics::{ArmModel, World};
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{
    armctl, assert_histogram_files, run, text, unique_instance, Telemetry, FIGURES,
};
use std::time::Duration;

#[test]
fn the_demo_walks_two_steps_and_every_tick_keeps_the_invariants() {
    let out_dir = tempfile::tempdir().unwrap();
    let out_path = out_dir.path().to_str().unwrap();
    let instance = unique_instance("demo");
    let out = run(
        armctl(),
        &["demo", "--json", "--instance", &instance, "--out", out_path],
        Duration::from_secs(240),
    );
    assert!(
        out.status.success(),
        "demo failed\nstdout:\n{}\nstderr:\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );

    let world = World::preset("default").expect("default world");
    let model = ArmModel::preset("default").expect("default arm");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let steps = report["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 2);
    for (step, base) in steps.iter().zip(&world.bases[1..3]) {
        assert_eq!(step["base"], base.name.as_str());
        assert_eq!(step["outcome"], "succeeded", "{step}");
        assert!(step["duration_s"].as_f64().unwrap() > 0.0);
        assert_eq!(step["axis"].as_array().unwrap().len(), 3);
    }
    // The first step lands on a base orthogonal to the one the arm starts on.
    assert!(world.bases[0].axis.dot(&world.bases[1].axis).abs() < 1e-9);
    for name in FIGURES {
        let h = &report["latency"][name];
        assert!(
            h["count"].as_u64().unwrap() > 0,
            "{name} recorded nothing: {h}"
        );
        assert!(h["p50_us"].as_f64().unwrap() <= h["p99_us"].as_f64().unwrap());
        assert!(h["p99_us"].as_f64().unwrap() <= h["max_us"].as_f64().unwrap());
    }
    assert_histogram_files(out_dir.path());
    // After two steps the support is end 0 on the third base, end 1 latched on the second.
    assert_eq!(report["final"]["latched"], serde_json::json!([true, true]));
    assert_eq!(
        report["final"]["latched_base"][0],
        world.bases[2].name.as_str()
    );
    assert_eq!(
        report["final"]["latched_base"][1],
        world.bases[1].name.as_str()
    );

    let t = Telemetry::read(&out_dir.path().join("telemetry.csv"));
    assert!(t.len() > 1000, "only {} telemetry rows", t.len());
    assert_eq!(report["telemetry_dropped"], 0);
    let counts = assert_walk_invariants(&t, &model, &world, 1000.0);
    let (latches, unlatches) = (counts.latches, counts.unlatches);
    assert_eq!(latches, 2, "two steps latch twice");
    assert_eq!(unlatches, 1, "the second step releases end 0 once");
}
