//! `armctl metrics` beside armsim and armd: the goals counted by outcome (one
//! step that succeeds, one stopped midway), the loop's ticks, the backend's health,
//! the daemon seen down once it stops (the totals kept), and the exposition
//! accepted by a checker the project did not write,
//! `promtool check metrics` (Debian's `prometheus` package, installed by the test if missing).
use inchworm_kinematics::World;
use inchworm_tests::debian_tool::debian_tool;
use inchworm_tests::{armctl, assert_succeeded, text, Running, Station};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// `promtool`, from Debian's `prometheus` (installed with apt-get when missing and root).
fn promtool() -> PathBuf {
    debian_tool("promtool", "prometheus")
}

/// `GET /metrics`: the status code, the content type and the body.
fn scrape(port: u16, path: &str) -> (u16, String, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect to armctl metrics");
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).unwrap();
    let (head, body) = answer.split_once("\r\n\r\n").expect("an HTTP answer");
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    let content_type = head
        .lines()
        .find_map(|l| l.strip_prefix("Content-Type: "))
        .unwrap_or("")
        .to_string();
    (code, content_type, body.to_string())
}

/// The value of the sample `name` (with its labels, as written) in `body`.
fn value(body: &str, name: &str) -> Option<f64> {
    body.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
}

/// Scrapes until `done` holds for the body, at most `limit`; returns that body.
fn scrape_until(port: u16, limit: Duration, done: impl Fn(&str) -> bool) -> String {
    let start = Instant::now();
    loop {
        let (_, _, body) = scrape(port, "/metrics");
        if done(&body) {
            return body;
        }
        assert!(
            start.elapsed() < limit,
            "the figures did not get there within {limit:?}:\n{body}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn the_metrics_count_a_step_and_a_stopped_one_and_promtool_accepts_them() {
    let promtool = promtool();
    let out = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let mut station = Station::start("metrics", "default", "default", out.path());
    let mut metrics = Running::spawn(
        "armctl metrics",
        armctl(),
        &["metrics", "--instance", &station.instance, "--port", "0"],
    );
    let mut first = String::new();
    BufReader::new(metrics.child.as_mut().unwrap().stdout.as_mut().unwrap())
        .read_line(&mut first)
        .unwrap();
    let url = first
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .unwrap_or_else(|| panic!("armctl metrics printed no loopback URL: {first:?}"));
    let port: u16 = url["http://127.0.0.1:".len()..]
        .trim_end_matches("/metrics")
        .parse()
        .unwrap();

    let (code, content_type, _) = scrape(port, "/");
    assert_eq!(code, 404);
    assert!(content_type.starts_with("text/plain"), "{content_type}");
    let body = scrape_until(port, Duration::from_secs(20), |b| {
        value(b, "inchworm_daemon_up") == Some(1.0)
    });
    assert_eq!(value(&body, "inchworm_backend_alive"), Some(1.0), "{body}");
    let ticks_before = value(&body, "inchworm_loop_ticks_total").unwrap();
    assert!(ticks_before > 0.0, "{body}");

    let step = station.armctl(
        &["step", &world.bases[1].name, "--json"],
        Duration::from_secs(120),
    );
    assert!(step.status.success(), "step: {}", text(&step.stderr));
    let succeeded = "inchworm_goals_total{outcome=\"succeeded\"}";
    let aborted = "inchworm_goals_total{outcome=\"aborted\"}";
    let body = scrape_until(port, Duration::from_secs(10), |b| {
        value(b, succeeded) == Some(1.0)
    });
    assert_eq!(value(&body, aborted), Some(0.0), "{body}");
    // The next step, stopped while it runs: aborted.
    let next = station.armctl(
        &["step", &world.bases[2].name, "--no-wait", "--json"],
        Duration::from_secs(60),
    );
    assert!(next.status.success(), "step: {}", text(&next.stderr));
    scrape_until(port, Duration::from_secs(20), |b| {
        value(b, "inchworm_goal_active") == Some(1.0)
    });
    let stop = station.armctl(&["stop"], Duration::from_secs(30));
    assert!(stop.status.success(), "stop: {}", text(&stop.stderr));
    let body = scrape_until(port, Duration::from_secs(30), |b| {
        value(b, aborted) == Some(1.0)
    });
    assert_eq!(value(&body, succeeded), Some(1.0), "{body}");
    let ticks_after = value(&body, "inchworm_loop_ticks_total").unwrap();
    assert!(
        ticks_after > ticks_before,
        "{ticks_before} -> {ticks_after}"
    );
    assert_eq!(value(&body, "inchworm_goal_active"), Some(0.0), "{body}");
    assert!(
        body.contains("# TYPE inchworm_missed_deadlines_total counter"),
        "{body}"
    );
    assert!(body.contains("inchworm_fault_active{fault="), "{body}");

    // The exposition as a checker the project did not write reads it.
    let mut check = Command::new(&promtool);
    check.args(["check", "metrics"]);
    let checked = {
        let mut child = check
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("promtool runs");
        child
            .stdin
            .take()
            .unwrap()
            .write_all(body.as_bytes())
            .unwrap();
        child.wait_with_output().unwrap()
    };
    assert_succeeded(
        &checked,
        &format!("promtool check metrics refused the exposition:\n{body}"),
    );
    eprintln!(
        "promtool check metrics: exit 0 {}{}({} lines, {ticks_after} ticks)",
        text(&checked.stdout).trim(),
        text(&checked.stderr).trim(),
        body.lines().count()
    );

    // The daemon stops: still answered, the daemon down, the totals kept.
    let (status, stderr) = station.terminate_daemon();
    assert!(status.success(), "armd exit {status:?}: {stderr}");
    let body = scrape_until(port, Duration::from_secs(10), |b| {
        value(b, "inchworm_daemon_up") == Some(0.0)
    });
    assert_eq!(value(&body, succeeded), Some(1.0), "{body}");
    assert_eq!(value(&body, aborted), Some(1.0), "{body}");
    assert!(value(&body, "inchworm_loop_ticks_total").unwrap() >= ticks_after);
    drop(metrics);
}
