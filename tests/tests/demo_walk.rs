//! The one-command demo walks two steps, and its telemetry shows that the
//! safety invariants held on every tick.
use inchworm_kinematics::{ArmModel, World};
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{
    assert_default_walk_succeeded, assert_histogram_files, latest_run, run_demo, run_demo_into,
    text, Telemetry, FIGURES,
};

#[test]
fn the_demo_walks_two_steps_and_every_tick_keeps_the_invariants() {
    let world = World::preset("default").expect("default world");
    let model = ArmModel::preset("default").expect("default arm");
    let demo = run_demo("demo", &[]);
    assert_default_walk_succeeded(&demo, &world);
    let report = &demo.report;
    let run_dir = &demo.run_dir;
    for step in report["steps"].as_array().expect("steps") {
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
    assert_histogram_files(run_dir);

    let t = Telemetry::read(&run_dir.join("telemetry.csv"));
    assert!(t.len() > 1000, "only {} telemetry rows", t.len());
    assert_eq!(report["telemetry_dropped"], 0);
    let counts = assert_walk_invariants(&t, &model, &world, 1000.0);
    let (latches, unlatches) = (counts.latches, counts.unlatches);
    assert_eq!(latches, 2, "two steps latch twice");
    assert_eq!(unlatches, 1, "the second step releases end 0 once");

    // A second demo into the same --out makes a run folder of its own: the first run's
    // records are kept as they were, and `latest` names the second.
    let first = std::fs::read(run_dir.join("telemetry.csv")).unwrap();
    let (out, _, second_dir) = run_demo_into("demo-again", demo.dir.path(), &[]);
    assert!(out.status.success(), "second demo: {}", text(&out.stderr));
    assert_ne!(&second_dir, run_dir);
    assert_eq!(std::fs::read(run_dir.join("telemetry.csv")).unwrap(), first);
    assert!(run_dir.join("walk.html").is_file());
    assert_eq!(
        std::fs::canonicalize(latest_run(demo.dir.path())).unwrap(),
        std::fs::canonicalize(&second_dir).unwrap()
    );
}
