//! Goals are planned off the command thread: while a slow plan runs, armd
//! keeps publishing status and refuses another goal `busy` (as while one
//! runs), and `armctl stop` ends the plan `aborted: stopped by request`
//! before any motion.
use inchworm_kinematics::World;
use inchworm_tests::{armctl, text, world_toml, Running, Station};
use nalgebra::{Point3, Unit, Vector3};
use std::time::{Duration, Instant};

/// Status samples taken while the plan runs.
const SAMPLES: usize = 5;
/// How long one sample may wait for a newer status than the one before.
const STATUS_WAIT: Duration = Duration::from_secs(10);

#[test]
fn status_keeps_coming_while_a_slow_plan_runs_and_stop_ends_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    // The default station and 10,000 more bases far out of reach, each on its plate: every
    // clearance check of a plan goes over 10,003 solids, so the demo walk plans slowly in
    // any build, and the same way every time.
    let mut world = World::preset("default").unwrap();
    let template = world.bases[0].clone();
    for i in 0..10_000 {
        let mut far = template.clone();
        far.name = format!("far-{i}");
        far.position = Point3::new(3.0 + (i % 100) as f64 * 0.2, (i / 100) as f64 * 0.2, 0.0);
        far.axis = Unit::new_normalize(Vector3::z());
        world.bases.push(far);
    }
    let path = dir.path().join("big.toml");
    std::fs::write(&path, world_toml(&world)).unwrap();
    let world_arg = path.to_str().unwrap();
    let station = Station::start(
        "planning_worker",
        world_arg,
        world_arg,
        &dir.path().join("out"),
    );
    let before = station.status();

    let began = Instant::now();
    let mut walk = Running::spawn(
        "armctl walk",
        armctl(),
        &[
            "walk",
            "wall",
            "ceiling",
            "--json",
            "--instance",
            &station.instance,
        ],
    );
    // Planning has begun once another goal is refused `busy` (an unknown base is refused
    // before any plan otherwise, so the probe never takes the worker itself).
    let limit = Duration::from_secs(120);
    loop {
        let probe = station.armctl(&["step", "nowhere", "--json"], limit);
        assert!(!probe.status.success());
        let said: serde_json::Value =
            serde_json::from_str(text(&probe.stdout).trim()).expect("refusal JSON");
        assert_eq!(said["outcome"], "rejected", "{said}");
        if said["cause"] == "busy" {
            break;
        }
        assert_eq!(said["cause"], "bad-request", "{said}");
        // The probe may come before the walk is taken: then it is refused for its name.
        let reason = said["reason"].as_str().unwrap_or_default();
        assert!(reason.starts_with("unknown base `nowhere`"), "{said}");
        assert!(reason.ends_with("and 9995 more)"), "{said}");
        let exited = walk.child.as_mut().unwrap().try_wait().unwrap();
        assert!(
            exited.is_none(),
            "the walk ended before the probe saw it planned"
        );
        assert!(began.elapsed() < limit, "the walk was never seen planning");
    }

    // Each sample waits for a status newer than the one before: the host may hold any
    // process back for a while, so two reads may see the same status, while a command
    // thread blocked by the plan shows none newer until the plan ends.
    let mut ticks: Vec<u64> = Vec::new();
    for _ in 0..SAMPLES {
        let last = ticks.last().copied();
        let s = station.wait_status(STATUS_WAIT, |s| {
            assert_eq!(s["goal"]["active"], false, "{s}");
            assert_eq!(
                s["q_commanded"], before["q_commanded"],
                "nothing moves while planning"
            );
            last.is_none_or(|last| s["tick"].as_u64().unwrap() > last)
        });
        ticks.push(s["tick"].as_u64().unwrap());
    }
    assert!(
        walk.child.as_mut().unwrap().try_wait().unwrap().is_none(),
        "the plan still runs after {SAMPLES} status samples ({ticks:?})"
    );

    let stop = station.armctl(&["stop"], limit);
    assert!(stop.status.success(), "{}", text(&stop.stderr));
    let (status, stdout, stderr) = walk.wait_with_output(Duration::from_secs(600));
    assert_eq!(status.code(), Some(1), "{stdout}{stderr}");
    let answer: serde_json::Value = serde_json::from_str(stdout.trim()).expect("walk JSON");
    assert_eq!(answer["accepted"], true, "{answer}");
    assert_eq!(answer["outcome"], "aborted", "{answer}");
    assert_eq!(answer["cause"], "stopped-by-request", "{answer}");
    assert_eq!(answer["reason"], "stopped by request", "{answer}");

    let after = station.status();
    assert_eq!(
        after["q_commanded"], before["q_commanded"],
        "the arm never moved"
    );
    assert_eq!(after["last_goal"]["outcome"], "aborted", "{after}");
    assert_eq!(after["last_goal"]["cause"], "stopped-by-request", "{after}");
    assert_eq!(
        after["last_goal"]["reason"], "stopped by request",
        "{after}"
    );
    assert_eq!(after["last_goal"]["id"], answer["goal_id"], "{after}");
    assert_eq!(after["support_base"], before["support_base"], "{after}");
}
