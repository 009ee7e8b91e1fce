//! armros2, the ROS 2 bridge, seen from a DDS implementation the project did
//! not write: Eclipse Cyclone DDS from PyPI (`tests/python/ros2_peer.py`, in
//! a venv of its own that `tests/python/venv.sh` makes), with the stock
//! message types declared in Python. Over the real armsim, armd and armros2:
//! the peer takes the transient-local URDF and station frames, sends a step
//! goal over ROS 2, sees `/joint_states` and `/tf` move while it runs, stops
//! it over the `std_srvs/srv/Trigger` service; the positions it last saw are
//! the daemon's and its `/tf` chain puts the far end where the telemetry
//! does. Then armd stops and `/diagnostics` says the daemon is gone.
//!
//! Both sides keep DDS on 127.0.0.1 (armros2 `--loopback-only`; the peer's
//! CYCLONEDDS_URI: loopback, no multicast, unicast peer 127.0.0.1) on a
//! domain id of this test's own. Nothing here asserts a time.
use inchworm_kinematics::{urdf::to_urdf, ArmModel, World};
use inchworm_tests::{armros2, latest_run, python, text, Running, Station, Telemetry};
use std::time::{Duration, Instant};

const PEER_LIMIT: Duration = Duration::from_secs(240);

/// A domain id of this test run's own (0 to 232 are valid; 0 is the default
/// every ROS 2 install uses, so it is left alone).
fn domain_id() -> String {
    (1 + std::process::id() % 200).to_string()
}

fn peer(args: &[&str]) -> serde_json::Value {
    let out = python::run_dds_script("ros2_peer.py", args, PEER_LIMIT);
    let stdout = text(&out.stdout);
    assert!(
        out.status.success(),
        "ros2_peer.py {args:?} failed:\n{stdout}\n{}",
        text(&out.stderr)
    );
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("peer JSON ({e}): {stdout}"))
}

/// armros2 for `instance` on `domain`, DDS on loopback only.
fn spawn_bridge(instance: &str, domain: &str) -> Running {
    Running::spawn(
        "armros2",
        armros2(),
        &[
            "--instance",
            instance,
            "--domain-id",
            domain,
            "--loopback-only",
        ],
    )
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn a_cyclone_dds_peer_sees_a_step_move_and_stops_it_over_ros_2() {
    let started = Instant::now();
    python::dds_python();
    eprintln!("venv ready in {:.1} s", started.elapsed().as_secs_f64());
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("ros2", "default", "default", out.path());
    let domain = domain_id();
    let bridge = spawn_bridge(&station.instance, &domain);

    let started = Instant::now();
    let seen = peer(&["--domain", &domain, "--step", "wall"]);
    eprintln!(
        "peer ran in {:.1} s: {} joint states, {} tf messages, moved {:.3} rad before the stop",
        started.elapsed().as_secs_f64(),
        seen["joint_states"],
        seen["tf"],
        seen["moved_at_stop_rad"]
    );

    // The goal went through the daemon's gate and the stop ended it.
    let results: Vec<&str> = seen["goal_results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    let accepted = results
        .iter()
        .find_map(|r| r.strip_suffix(" accepted: step to wall"))
        .unwrap_or_else(|| panic!("no acceptance in {results:?}"));
    let aborted = results
        .iter()
        .find(|r| r.starts_with(&format!("{accepted} aborted")))
        .unwrap_or_else(|| panic!("{accepted} did not abort: {results:?}"));
    assert!(aborted.contains("stop"), "{aborted}");
    assert_eq!(seen["stop_reply"]["success"], true, "{seen}");
    let status = station.status();
    assert_eq!(status["last_goal"]["outcome"], "aborted", "{status}");
    assert_eq!(
        format!("goal {}", status["last_goal"]["id"]),
        accepted,
        "{status}"
    );

    // It moved while the peer watched, and what it saw last is the held arm.
    assert!(seen["joint_states"].as_u64().unwrap() > 10, "{seen}");
    assert!(seen["tf"].as_u64().unwrap() > 10, "{seen}");
    assert!(seen["moved_rad"].as_f64().unwrap() > 0.05, "{seen}");
    let held = numbers(&status["q_measured"]);
    let last = numbers(&seen["final_position"]);
    for (a, b) in held.iter().zip(&last) {
        assert!((a - b).abs() < 1e-9, "daemon {held:?} vs ROS 2 {last:?}");
    }

    // The latched topics: the URDF and every base and plate.
    let model = ArmModel::preset("default").unwrap();
    assert_eq!(
        seen["robot_description_bytes"].as_u64().unwrap() as usize,
        to_urdf(&model).len()
    );
    let world = World::preset("default").unwrap();
    let frames: Vec<&str> = seen["tf_static_frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    for base in &world.bases {
        for prefix in ["base_", "plate_"] {
            let name = format!("{prefix}{}", base.name);
            assert!(frames.contains(&name.as_str()), "{name} not in {frames:?}");
        }
    }
    let diagnostics = seen["diagnostics"].as_array().unwrap();
    assert!(
        diagnostics
            .iter()
            .any(|d| d["level"] == 0 && d["name"] == "inchworm: daemon"),
        "{diagnostics:?}"
    );

    // The bridge killed during a goal it sent: the goal runs to its outcome.
    let sent = peer(&["--domain", &domain, "--send-step", "wall"]);
    let id: u64 = sent["accepted"]
        .as_str()
        .and_then(|a| a.strip_prefix("goal "))
        .and_then(|a| a.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no goal id in {sent}"));
    bridge.signal(libc::SIGKILL);
    drop(bridge);
    let ended = station.wait_status(Duration::from_secs(120), |s| {
        s["last_goal"]["id"] == id && s["goal"]["active"] == false
    });
    assert_eq!(ended["last_goal"]["outcome"], "succeeded", "{ended}");

    // The far end from the /tf chain is where the daemon's telemetry puts it
    // while the arm held after the stop (the rows whose joints the peer saw last).
    let bridge = spawn_bridge(&station.instance, &domain);
    // A peer that waits for /diagnostics to say the daemon is gone, once it has said it lives.
    let mut watcher = Running::spawn_command(
        "ros2_peer.py --expect-gone",
        std::process::Command::new(python::dds_python())
            .arg(python::script_path("ros2_peer.py"))
            .args(["--domain", &domain, "--expect-gone"]),
    );
    let mut watcher_out =
        std::io::BufReader::new(watcher.child.as_mut().unwrap().stdout.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut watcher_out, &mut line).unwrap();
    assert_eq!(
        line.trim(),
        "live",
        "the peer never saw the daemon live: {line}"
    );
    let (exit, err) = station.terminate_daemon();
    assert!(exit.success(), "armd: {err}");
    let telemetry = Telemetry::read(&latest_run(out.path()).join("telemetry.csv"));
    let held_row = (0..telemetry.len())
        .find(|&row| {
            (0..7)
                .all(|j| (telemetry.get(row, &format!("q_meas_{}", j + 1)) - last[j]).abs() < 1e-9)
        })
        .expect("a telemetry row with the joints the peer saw last");
    let end1 = numbers(&seen["end1_world"]);
    for (k, axis) in ["end1_x", "end1_y", "end1_z"].iter().enumerate() {
        let recorded = telemetry.get(held_row, axis);
        assert!(
            (recorded - end1[k]).abs() < 1e-6,
            "{axis}: telemetry {recorded} vs /tf {}",
            end1[k]
        );
    }

    // armd is gone: the bridge says so on /diagnostics.
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut watcher_out, &mut rest).unwrap();
    let (exit, _, err) = watcher.wait_with_output(PEER_LIMIT);
    assert!(exit.success(), "ros2_peer.py --expect-gone: {rest}\n{err}");
    let gone: serde_json::Value = serde_json::from_str(rest.trim()).expect("peer JSON");
    let message = gone["gone"]["message"].as_str().unwrap();
    assert_eq!(gone["gone"]["level"], 2, "{gone}");
    assert!(message.contains("is gone"), "{message}");
    drop(bridge);
}
