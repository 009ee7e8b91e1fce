//! Jogging over the real binaries (armsim, armd, armctl over iceoryx2): the deadman
//! brings a jog to a hold once commands stop; a jog in double support is refused; a
//! jog towards a solid stops short of the planner's margin naming the link and the
//! solid; the next step plans from where the jog left the arm; and `armctl jog
//! latency` prints its figures. Every telemetry row is held to the walk's invariants.
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, CollisionModel, JointVector, World};
use inchworm_protocol::{Command, CommandClient, Node, PhaseCode, Status, TopicSubscriber};
use inchworm_tests::estop::{estop_when, release_and_reset};
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{
    assert_refused_saying, default_presets, joints, latest_run, stdout_json, text, Station,
    Telemetry,
};
use serde_json::Value;
use std::time::{Duration, Instant};

const LONG: Duration = Duration::from_secs(120);
const SHORT: Duration = Duration::from_secs(30);

#[test]
fn the_deadman_holds_a_released_jog_and_the_next_step_plans_from_there() {
    let out = tempfile::tempdir().unwrap();
    let (model, world) = default_presets();
    let mut station = Station::start("jogdeadman", "default", "default", out.path());
    let before = joints(&station.status(), "q_commanded");

    // Joint 1 at 0.2 rad/s for 0.5 s of commands, then none: the arm holds.
    let node = Node::open_named(&station.instance, "jog-test").unwrap();
    let client = CommandClient::open(&node).unwrap();
    let status = TopicSubscriber::<Status>::open(&node).unwrap();
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(500) {
        let r = client
            .call(&Command::jog_joint(1, 0.2, 0), Duration::from_secs(5))
            .unwrap();
        assert!(r.is_accepted(), "{}", r.reason);
        std::thread::sleep(Duration::from_millis(50));
    }
    let last_command = Instant::now();
    let mut held_after = None;
    while last_command.elapsed() < Duration::from_secs(5) {
        if let Ok(Some(s)) = status.latest() {
            if s.jog_active == 0 {
                held_after = Some(last_command.elapsed());
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let held_after = held_after.expect("the jog came to a hold");
    // The last command was good for 200 ms, then 0.2 rad/s decelerates at 1 rad/s^2 in
    // 0.2 s: a hold well within a second (a loaded machine adds to it).
    assert!(held_after < Duration::from_secs(2), "{held_after:?}");
    let s = station.status();
    assert_eq!(s["phase"], "idle");
    assert_eq!(s["jog"]["active"], false);
    assert_eq!(
        s["jog"]["stopped"],
        Value::Null,
        "the deadman ended it, no limit"
    );
    let after = joints(&s, "q_commanded");
    let moved = after[0] - before[0];
    // At least 0.5 s of commands at up to 0.2 rad/s, with the ramps.
    assert!(moved > 0.05 && moved < 0.25, "joint 1 moved {moved} rad");
    assert!(
        after.iter().zip(&before).skip(1).all(|(a, b)| a == b),
        "only joint 1 moved"
    );
    assert_eq!(
        s["magnet_on"],
        serde_json::json!([true, false]),
        "no magnet touched"
    );
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(joints(&station.status(), "q_commanded"), after, "it holds");

    // armctl's own jog: a Cartesian one, in the end's frame.
    let jog = station.armctl(
        &[
            "jog",
            "cartesian",
            "0",
            "0",
            "-0.02",
            "--frame",
            "end",
            "--for",
            "0.4",
            "--json",
        ],
        SHORT,
    );
    assert!(
        jog.status.success(),
        "{}{}",
        text(&jog.stdout),
        text(&jog.stderr)
    );
    assert_eq!(stdout_json(&jog)["accepted"], true);

    // The next step plans from where the jogs left the arm.
    station.step_succeeds("wall", LONG);

    // A jog while a goal runs is refused.
    let walk = station.armctl(&["step", "ceiling", "--no-wait"], LONG);
    assert!(walk.status.success());
    station.wait_status(LONG, |s| s["goal"]["active"] == true);
    let refused = station.armctl(&["jog", "joint", "3", "0.1"], SHORT);
    assert_refused_saying(&refused, "a goal is running");
    station.wait_status(LONG, |s| s["goal"]["active"] == false);

    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "{stderr}");
    let t = Telemetry::read(&latest_run(out.path()).join("telemetry.csv"));
    assert_walk_invariants(&t, &model, &world, 1000.0);
    let jog_rows = (0..t.len()).filter(|&i| t.get(i, "jog") > 0.5).count();
    assert!(jog_rows > 500, "{jog_rows} jogging rows");
    for i in 0..t.len() {
        if t.get(i, "jog") > 0.5 {
            assert_eq!(t.get(i, "phase") as u8, PhaseCode::Idle as u8, "row {i}");
            assert_eq!(t.get(i, "magnet0"), t.get(i, "latched0"), "row {i}");
        }
    }
}

#[test]
fn a_jog_in_double_support_is_refused() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("jogdouble", "default", "default", out.path());
    let walk = station.armctl(&["step", "wall", "--no-wait"], LONG);
    assert!(walk.status.success());
    // Hold the arm in double support: an emergency stop there, released and reset.
    estop_when(&station.instance, LONG, "double support", |s| {
        s.phase() == Ok(PhaseCode::DoubleSupport)
    });
    station.wait_status(SHORT, |s| s["estop"]["state"] == "braked");
    release_and_reset(&station, SHORT);
    let s = station.status();
    assert_eq!(s["latched"], serde_json::json!([true, true]));
    let jog = station.armctl(&["jog", "joint", "4", "0.1"], SHORT);
    assert_refused_saying(&jog, "jog refused: the arm stands in double support");
    let s = station.status();
    assert_eq!(
        s["magnet_on"],
        serde_json::json!([true, true]),
        "no magnet released"
    );
    let _ = station.terminate_daemon();
}

#[test]
fn a_jog_towards_a_solid_stops_short_of_the_margin_naming_link_and_solid() {
    let out = tempfile::tempdir().unwrap();
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("module").unwrap();
    let mut station = Station::start("jogsolid", "module", "module", out.path());
    // Joint 2 swings the whole arm over: one way or the other it meets the module's
    // floor, its wall or a plate before its limit.
    let mut stopped = None;
    for speed in ["0.25", "-0.25"] {
        let jog = station.armctl(&["jog", "joint", "2", speed, "--for", "30", "--json"], LONG);
        assert!(
            jog.status.success(),
            "{}{}",
            text(&jog.stdout),
            text(&jog.stderr)
        );
        let said = stdout_json(&jog);
        if let Some(why) = said["stopped"].as_str() {
            if why.contains("solid") {
                stopped = Some((why.to_string(), said));
                break;
            }
        }
    }
    let (why, said) = stopped.expect("a jog of joint 2 meets a solid one way");
    assert!(
        why.starts_with("link ") && why.contains("margin of solid `"),
        "{why}"
    );
    // Short of the margin, measured with the exact capsules (parry3d), not the
    // planner's spheres.
    let q = JointVector::from_iterator(
        said["q_commanded"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap()),
    );
    let s = station.status();
    let support = if s["support_end"] == 0 {
        ArmEnd::End0
    } else {
        ArmEnd::End1
    };
    assert_eq!(support, ArmEnd::End0);
    let root = world.bases[0].frame(world.start_roll) * ArmEnd::End0.latch_offset();
    let chain = Chain::new(&model, support);
    // 0.02 m: the planner's face standoff (`StepTuning::face_standoff`), the magnet
    // face's own end of the end links left out, as the planner leaves it.
    let clearance = CollisionModel::new(&model, &world, 0.02).clearance(&chain, &root, &q);
    assert!(
        clearance.distance >= 0.009,
        "the jog stopped {:.4} m from an obstacle, inside the 0.01 m margin",
        clearance.distance
    );
    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "{stderr}");
    let t = Telemetry::read(&latest_run(out.path()).join("telemetry.csv"));
    assert_walk_invariants(&t, &model, &world, 1000.0);
}

#[test]
fn jog_latency_prints_its_percentiles_against_the_loop_period() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("joglatency", "default", "default", out.path());
    let run = station.armctl(&["jog", "latency", "--samples", "10", "--json"], LONG);
    assert!(
        run.status.success(),
        "{}{}",
        text(&run.stdout),
        text(&run.stderr)
    );
    let v = stdout_json(&run);
    assert_eq!(v["samples"], 10);
    let (p50, p99) = (v["p50_ms"].as_f64().unwrap(), v["p99_ms"].as_f64().unwrap());
    assert!(p50 > 0.0 && p99 >= p50, "{v}");
    assert_eq!(v["period_ms"], 1.0);
    let _ = station.terminate_daemon();
}
