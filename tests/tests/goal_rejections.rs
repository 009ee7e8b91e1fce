//! Goals that cannot be met are rejected before any motion, with a reason.
use inchworm_kinematics::World;
use inchworm_protocol::{AbortCause, Command, CommandClient, Node, PROTOCOL_VERSION};
use inchworm_tests::{joints, text, world_toml, Station};
use nalgebra::{Point3, Vector3};
use std::time::Duration;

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
        text(&unreachable.stderr)
            .contains("out of reach from base `floor`: 5.000 m away, the arm reaches 0.79"),
        "{}",
        text(&unreachable.stderr)
    );

    // A name longer than the wire holds is refused at the client, never cut.
    let long = format!("{}_TYPO_not_a_base", "b".repeat(32));
    let too_long = station.armctl(&["step", &long], Duration::from_secs(30));
    assert_eq!(too_long.status.code(), Some(1));
    assert!(
        text(&too_long.stderr)
            .contains("is 48 bytes, longer than the 32-byte limit of a base name"),
        "{}",
        text(&too_long.stderr)
    );
    // A wait of 0 or less is refused before anything is sent.
    for bad in ["0", "-1"] {
        let out = station.armctl(
            &["step", &world.bases[1].name, "--timeout", bad],
            Duration::from_secs(30),
        );
        assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
        assert!(
            text(&out.stderr).contains("the wait for a goal's outcome must be positive"),
            "{}",
            text(&out.stderr)
        );
    }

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
    assert!(!r.is_accepted(), "{:?}", r.reason);
    assert_eq!(r.cause(), Ok(AbortCause::BadRequest), "{:?}", r.reason);
    assert_eq!(r.reason.as_str(), "malformed command: unknown kind 42");
    let mut no_base = Command::step(&world.bases[1].name).unwrap();
    no_base.base_count = 0;
    let r = client.call(&no_base, Duration::from_secs(5)).unwrap();
    assert!(!r.is_accepted(), "{:?}", r.reason);
    assert_eq!(r.cause(), Ok(AbortCause::BadRequest), "{:?}", r.reason);
    let mut old = Command::step(&world.bases[1].name).unwrap();
    old.version = PROTOCOL_VERSION + 1;
    let r = client.call(&old, Duration::from_secs(5)).unwrap();
    assert!(!r.is_accepted(), "{:?}", r.reason);
    assert_eq!(r.cause(), Ok(AbortCause::BadRequest), "{:?}", r.reason);

    let after = station.status();
    assert_eq!(
        joints(&before, "q_commanded"),
        joints(&after, "q_commanded"),
        "a rejected goal moved the arm"
    );
    assert_eq!(after["phase"], "idle");
    assert_eq!(after["goal"]["active"], false);

    // A goal while another runs is rejected as busy, not queued.
    let first = station.armctl(
        &["step", &world.bases[1].name, "--no-wait"],
        Duration::from_secs(60),
    );
    assert!(first.status.success(), "{}", text(&first.stderr));
    let second = station.armctl(
        &["step", &world.bases[2].name, "--json"],
        Duration::from_secs(30),
    );
    assert!(!second.status.success());
    let refused: serde_json::Value =
        serde_json::from_str(text(&second.stdout).trim()).expect("refusal JSON");
    assert_eq!(refused["outcome"], "rejected", "{refused}");
    assert_eq!(refused["cause"], "busy", "{refused}");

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
    assert_eq!(last["last_goal"]["cause"], "stopped-by-request", "{last}");
    assert_eq!(last["latched"][0], true);
}
