//! The demo on the physics backend: the same two steps as on the kinematic
//! one, with inertia, force-based motors and welded latches, and the same
//! invariants on every telemetry row.
use inchworm_kinematics::{ArmModel, World};
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{assert_default_walk_succeeded, run_demo, Telemetry};

#[test]
fn the_demo_walks_on_the_physics_backend_and_every_tick_keeps_the_invariants() {
    let world = World::preset("default").expect("default world");
    let model = ArmModel::preset("default").expect("default arm");
    let demo = run_demo("demo-physics", &["--backend", "physics"]);
    assert_default_walk_succeeded(&demo, &world);
    let report = &demo.report;
    let run_dir = &demo.run_dir;

    let t = Telemetry::read(&run_dir.join("telemetry.csv"));
    assert!(t.len() > 1000, "only {} telemetry rows", t.len());
    let counts = assert_walk_invariants(&t, &model, &world, 1000.0);
    assert_eq!(counts.latches, 2, "two steps latch twice");
    assert_eq!(counts.unlatches, 1, "the second step releases end 0 once");

    // A tracking backend lags: the measured joints are not the setpoints.
    let worst_gap = (0..t.len())
        .flat_map(|i| {
            let t = &t;
            (1..=7).map(move |j| {
                (t.get(i, &format!("q_meas_{j}")) - t.get(i, &format!("q_set_{j}"))).abs()
            })
        })
        .fold(0.0, f64::max);
    assert!(
        worst_gap > 1e-6,
        "the physics backend tracks with some error, got {worst_gap}"
    );

    // The report's tracking error is that of the telemetry.
    let joints = report["tracking"]["joint_rad"]
        .as_array()
        .expect("tracking per joint");
    assert_eq!(joints.len(), 7);
    let reported_max = joints
        .iter()
        .map(|j| j["max"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        (reported_max - worst_gap).abs() < 1e-9,
        "reported {reported_max}, telemetry {worst_gap}"
    );
    for j in joints {
        assert!(j["p50"].as_f64().unwrap() <= j["p99"].as_f64().unwrap());
        assert!(j["p99"].as_f64().unwrap() <= j["max"].as_f64().unwrap());
    }
    let capture = &report["tracking"]["capture_position_m"];
    assert_eq!(capture["count"], 2, "two captures: {capture}");
    assert!(
        capture["max"].as_f64().unwrap() <= world.envelope.position_tolerance,
        "{capture}"
    );
    assert!(
        report["tracking"]["capture_angle_rad"]["max"]
            .as_f64()
            .unwrap()
            <= world.envelope.angle_tolerance
    );
}
