//! Goals that cannot be met are rejected before any motion, with a reason.
use inchworm_kinematics::World;
use inchworm_protocol::{Command, CommandClient, Node, PROTOCOL_VERSION};
use inchworm_tests::{text, world_toml, Station};
use nalgebra::{Point3, Vector3};
use std::time::Duration;

fn q_of(status: &serde_json::Value) -> Vec<f64> {
    status["q_commanded"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn impossible_goals_are_rejected_with_reasons_and_the_arm_stays_put() {
    let dir = tempfile::tempdir().unwrap();
    let mut world = World::preset("default").unwrap();
    let mut far = world.bases[1].clone();
    far.name = "far_away".into();
    far.position = Point3::new(5.0, 0.0, 0.0);
    far.axis = nalgebra::Unit::new_normalize(Vector3::z());
    world.bases.push(far);
    let world_path = dir.path().join("world.toml");
    std::fs::write(&world_path, world_toml(&world)).unwrap();
    let world_arg = world_path.to_str().unwrap();
    let station = Station::start("reject", world_arg, world_arg, &dir.path().join("out"));
    let before = station.status();

    let unknown = station.armctl(&["step", "nowhere"], Duration::from_secs(30));
    assert!(!unknown.status.success());
    assert!(
        text(&unknown.stderr).contains("unknown base `nowhere`"),
        "{}",
        text(&unknown.stderr)
    );

    let unreachable = station.armctl(&["step", "far_away"], Duration::from_secs(60));
    assert!(!unreachable.status.success());
    assert!(
        text(&unreachable.stderr).contains("out of reach"),
        "{}",
        text(&unreachable.stderr)
    );

    let occupied = station.armctl(&["step", &world.bases[0].name], Duration::from_secs(30));
    assert!(!occupied.status.success());
    assert!(
        text(&occupied.stderr).contains("occupied"),
        "{}",
        text(&occupied.stderr)
    );

    // Malformed requests straight over the wire.
    inchworm_protocol::set_log_level_quiet();
    let node = Node::open(&station.instance).unwrap();
    let client = CommandClient::open(&node).unwrap();
    let mut bad_kind = Command::stop();
    bad_kind.kind = 42;
    let r = client.call(&bad_kind, Duration::from_secs(5)).unwrap();
    assert!(
        !r.is_accepted() && r.reason.as_str().contains("malformed"),
        "{:?}",
        r.reason
    );
    let mut no_base = Command::step(&world.bases[1].name);
    no_base.base_count = 0;
    let r = client.call(&no_base, Duration::from_secs(5)).unwrap();
    assert!(
        !r.is_accepted() && r.reason.as_str().contains("malformed"),
        "{:?}",
        r.reason
    );
    let mut old = Command::step(&world.bases[1].name);
    old.version = PROTOCOL_VERSION + 1;
    let r = client.call(&old, Duration::from_secs(5)).unwrap();
    assert!(
        !r.is_accepted() && r.reason.as_str().contains("version"),
        "{:?}",
        r.reason
    );

    let after = station.status();
    assert_eq!(q_of(&before), q_of(&after), "a rejected goal moved the arm");
    assert_eq!(after["phase"], "idle");
    assert_eq!(after["goal"]["active"], false);

    // A goal while another runs is rejected as busy, not queued.
    let first = station.armctl(
        &["step", &world.bases[1].name, "--no-wait"],
        Duration::from_secs(60),
    );
    assert!(first.status.success(), "{}", text(&first.stderr));
    let second = station.armctl(&["step", &world.bases[2].name], Duration::from_secs(30));
    assert!(!second.status.success());
    assert!(
        text(&second.stderr).contains("busy"),
        "{}",
        text(&second.stderr)
    );

    // Stop: the running goal decelerates to a hold and ends aborted, with the reason.
    let stop = station.armctl(&["stop"], Duration::from_secs(30));
    assert!(stop.status.success(), "{}", text(&stop.stderr));
    let start = std::time::Instant::now();
    let last = loop {
        let s = station.status();
        if s["goal"]["active"] == false && s["last_goal"]["outcome"] != "none" {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the goal did not end after stop: {s}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(last["last_goal"]["outcome"], "aborted", "{last}");
    assert!(
        last["last_goal"]["reason"]
            .as_str()
            .unwrap()
            .contains("stopped"),
        "{last}"
    );
    assert_eq!(last["latched"][0], true);
}
