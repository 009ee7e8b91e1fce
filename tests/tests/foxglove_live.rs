//! `armctl view --foxglove` beside armsim and armd: a Foxglove WebSocket client
//! the project did not write (PyPI's `websockets`, with the CDR decoded by
//! PyPI's `rosbags`; `tests/python/foxglove_client.py`) connects through the
//! view's gate, is advertised every channel of `run.mcap`, subscribes, and
//! decodes `/joint_states` while a step runs: the positions move, and each one
//! sent with a status is the measured joints the telemetry recorded at that
//! status's tick. The gate refuses a foreign Host or Origin, a second Host or
//! Origin header and a path without the token, as the HTML view does; a port
//! in use is a clear error.
use inchworm_kinematics::World;
use inchworm_tests::live_view::printed_url;
use inchworm_tests::python::{run_script, venv_python};
use inchworm_tests::{armctl, latest_run, run, text, Running, Station, Telemetry};
use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// `armctl view --foxglove` once it has printed its URL: the process, the URL, the port.
fn start_feed(instance: &str) -> (Running, String, u16) {
    let mut feed = Running::spawn(
        "armctl view --foxglove",
        armctl(),
        &["view", "--foxglove", "--instance", instance, "--port", "0"],
    );
    let url = printed_url(&mut feed, "ws://127.0.0.1:");
    let port = url["ws://127.0.0.1:".len()..]
        .split('/')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    (feed, url, port)
}

/// A WebSocket handshake to the feed with these header lines; the answer's status code.
fn handshake(port: u16, path: &str, headers: &[String]) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect to the feed");
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut head = format!(
        "GET {path} HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n"
    );
    for h in headers {
        head += h;
        head += "\r\n";
    }
    head += "\r\n";
    s.write_all(head.as_bytes()).unwrap();
    // The answer's head (a refusal closes; an accepted upgrade stays open).
    let mut answer = Vec::new();
    let mut byte = [0u8; 1];
    while !answer.ends_with(b"\r\n\r\n") && s.read(&mut byte).unwrap_or(0) == 1 {
        answer.push(byte[0]);
    }
    let mut rest = String::new();
    if !answer.starts_with(b"HTTP/1.1 101") {
        let _ = s.read_to_string(&mut rest);
    }
    let answer = format!("{}{rest}", String::from_utf8_lossy(&answer));
    let code = answer
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status line: {answer:?}"));
    (code, answer)
}

#[test]
fn a_foxglove_client_decodes_live_joint_states_that_are_the_daemons() {
    venv_python();
    let out = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let mut station = Station::start("foxglove-live", "default", "default", out.path());
    let (feed, url, port) = start_feed(&station.instance);
    println!("feed: {url}");
    let token_path = url["ws://127.0.0.1:".len()..]
        .split_once('/')
        .map(|(_, p)| format!("/{p}"))
        .unwrap();
    let host = format!("Host: 127.0.0.1:{port}");

    // The gate, as for the HTML view.
    let (code, answer) = handshake(port, &token_path, std::slice::from_ref(&host));
    assert_eq!(code, 101, "the feed's own Host and token: {answer}");
    assert!(
        answer.contains("foxglove.sdk.v1"),
        "the subprotocol in the answer: {answer}"
    );
    let refused = [
        (
            "a foreign Host",
            token_path.clone(),
            vec![format!("Host: evil.example:{port}")],
            403,
        ),
        (
            "a foreign Origin",
            token_path.clone(),
            vec![host.clone(), "Origin: http://evil.example".to_string()],
            403,
        ),
        (
            "a second Host",
            token_path.clone(),
            vec![host.clone(), "Host: evil.example".to_string()],
            400,
        ),
        (
            "a second Origin",
            token_path.clone(),
            vec![
                host.clone(),
                format!("Origin: http://127.0.0.1:{port}"),
                "Origin: http://evil.example".to_string(),
            ],
            400,
        ),
        ("no token", "/".to_string(), vec![host.clone()], 403),
    ];
    for (what, path, headers, expected) in refused {
        let (code, answer) = handshake(port, &path, &headers);
        println!("{what}: {}", answer.lines().next().unwrap_or(""));
        assert_eq!(code, expected, "{what}: {answer}");
    }

    // A step runs while the client reads.
    let step = station.armctl(
        &["step", &world.bases[1].name, "--no-wait", "--json"],
        Duration::from_secs(60),
    );
    assert!(step.status.success(), "step: {}", text(&step.stderr));
    let client = run_script(
        "foxglove_client.py",
        &[&url, "300", "60"],
        Duration::from_secs(90),
    );
    assert!(
        client.status.success(),
        "the Foxglove client failed:\n{}",
        text(&client.stderr)
    );
    let got: serde_json::Value = serde_json::from_slice(&client.stdout).expect("client JSON");
    let channels = got["channels"].as_object().unwrap();
    for topic in inchworm_recording::channels::TOPICS {
        assert!(
            channels.contains_key(topic),
            "{topic} not advertised: {channels:?}"
        );
    }
    assert_eq!(channels["/joint_states"]["encoding"], "cdr");
    assert_eq!(
        channels["/joint_states"]["schemaName"],
        "sensor_msgs/msg/JointState"
    );
    assert_eq!(
        got["statics"],
        serde_json::json!(["/robot_description", "/scene", "/tf_static"]),
        "the statics, once per subscriber"
    );
    let states = got["joint_states"].as_array().unwrap();
    assert_eq!(states.len(), 300);
    let positions: Vec<Vec<f64>> = states
        .iter()
        .map(|s| {
            s["position"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert!(positions.iter().all(|p| p.len() == 7));
    assert_eq!(states[0]["names"][0], "joint_1");
    let moved = (0..7)
        .map(|j| {
            let (lo, hi) = positions.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                (lo.min(p[j]), hi.max(p[j]))
            });
            hi - lo
        })
        .fold(0.0, f64::max);
    println!(
        "{} joint states; the joints moved up to {moved:.4} rad",
        states.len()
    );
    assert!(moved > 0.01, "the positions did not move ({moved} rad)");
    let times: Vec<u64> = states
        .iter()
        .map(|s| s["log_time"].as_u64().unwrap())
        .collect();
    assert!(times.windows(2).all(|w| w[0] < w[1]), "log times rise");

    // Each joint state sent with a status is the measured joints at its tick.
    let goal = station.wait_status(Duration::from_secs(120), |s| s["goal"]["active"] == false);
    assert_eq!(goal["last_goal"]["outcome"], "succeeded", "{goal}");
    let (exit, err) = station.terminate_daemon();
    assert!(exit.success(), "armd: {err}");
    drop(feed);
    let t = Telemetry::read(&latest_run(out.path()).join("telemetry.csv"));
    let rows: HashMap<u64, usize> = (0..t.len()).map(|r| (t.get(r, "tick") as u64, r)).collect();
    let mut matched = 0;
    for (state, p) in states.iter().zip(&positions) {
        let Some(tick) = state["tick"].as_f64() else {
            continue;
        };
        let row = *rows
            .get(&(tick as u64))
            .unwrap_or_else(|| panic!("tick {tick} is not in the telemetry"));
        for (j, v) in p.iter().enumerate() {
            let recorded = t.get(row, &format!("q_meas_{}", j + 1));
            assert!(
                (v - recorded).abs() < 1e-8,
                "tick {tick}: joint {} sent {v}, recorded {recorded}",
                j + 1
            );
        }
        matched += 1;
    }
    println!(
        "{matched} of {} joint states came with their status's tick and match the telemetry",
        states.len()
    );
    assert!(
        matched * 2 >= states.len(),
        "only {matched} joint states had a status"
    );
}

#[test]
fn a_port_in_use_is_a_clear_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let out = run(
        armctl(),
        &[
            "view",
            "--foxglove",
            "--instance",
            "foxglove-port-taken",
            "--port",
            &port,
        ],
        Duration::from_secs(30),
    );
    let err = text(&out.stderr);
    println!("port in use: {}", err.trim());
    assert!(!out.status.success());
    assert!(
        err.contains(&format!("cannot listen on 127.0.0.1:{port}")) && err.contains("in use"),
        "{err}"
    );
}
