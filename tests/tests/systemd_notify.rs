//! Issue 17: systemd readiness and watchdog, over the real armd, with a `NOTIFY_SOCKET`
//! this test listens on as systemd would: no `READY=1` while armd waits for its backend;
//! `READY=1` once armsim answers; `WATCHDOG=1` while the loop keeps its deadlines; after
//! a stall of the whole process (SIGSTOP for 1.5 s, which makes the loop miss about 1500
//! deadlines) the watchdog is not pinged and `STATUS=` says why, then the pings resume;
//! `STOPPING=1` on SIGTERM. The shipped unit files pass `systemd-analyze verify`.
use inchworm_tests::debian_tool::debian_tool;
use inchworm_tests::{armd, armsim, unique_instance, Running, UNPRIVILEGED_ARMD_FLAGS};
use std::os::unix::net::UnixDatagram;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The messages that reach `socket` within `limit`, one datagram each, until `done` holds.
fn read_until(
    socket: &UnixDatagram,
    limit: Duration,
    mut done: impl FnMut(&str) -> bool,
) -> (Vec<String>, bool) {
    let start = Instant::now();
    let mut seen = Vec::new();
    let mut buf = [0u8; 4096];
    while start.elapsed() < limit {
        socket
            .set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        if let Ok(n) = socket.recv(&mut buf) {
            let message = String::from_utf8_lossy(&buf[..n]).to_string();
            let finished = done(&message);
            seen.push(message);
            if finished {
                return (seen, true);
            }
        }
    }
    (seen, false)
}

fn has_line(message: &str, line: &str) -> bool {
    message.lines().any(|l| l == line)
}

#[test]
fn armd_says_ready_with_a_live_backend_and_pings_only_while_it_keeps_its_deadlines() {
    // Both binaries first: a build must not eat into the waits below.
    let (armd, armsim) = (armd(), armsim());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notify.sock");
    let socket = UnixDatagram::bind(&path).unwrap();
    let instance = unique_instance("systemd_notify");
    let out = dir.path().join("out");
    let child = Command::new(armd)
        .args(["--instance", &instance, "--out", out.to_str().unwrap()])
        .args(UNPRIVILEGED_ARMD_FLAGS)
        .env("NOTIFY_SOCKET", &path)
        // Ping every 250 ms.
        .env("WATCHDOG_USEC", "500000")
        .env_remove("WATCHDOG_PID")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let daemon = Running {
        child: Some(child),
        name: "armd".into(),
    };

    // No backend yet: a status line, never READY or a ping.
    let (waiting, _) = read_until(&socket, Duration::from_secs(2), |_| false);
    assert!(
        waiting
            .iter()
            .any(|m| m.contains("STATUS=loop starting; waiting for the backend")),
        "{waiting:?}"
    );
    assert!(
        !waiting
            .iter()
            .any(|m| has_line(m, "READY=1") || has_line(m, "WATCHDOG=1")),
        "nothing is ready without a backend: {waiting:?}"
    );

    let _sim = Running::spawn("armsim", armsim, &["--instance", &instance]);
    let (to_ready, ready) =
        read_until(&socket, Duration::from_secs(60), |m| has_line(m, "READY=1"));
    assert!(ready, "READY=1 once armsim answers: {to_ready:?}");
    assert!(!to_ready.iter().any(|m| has_line(m, "WATCHDOG=1")));

    let mut pings = 0;
    let (_, _) = read_until(&socket, Duration::from_secs(2), |m| {
        pings += has_line(m, "WATCHDOG=1") as usize;
        false
    });
    assert!(
        pings >= 3,
        "pinged while the loop keeps its deadlines: {pings} pings in 2 s"
    );

    // The whole process stalls: the loop misses its deadlines for 1.5 s.
    daemon.signal(libc::SIGSTOP);
    let stat = format!("/proc/{}/stat", daemon.pid());
    let stopped = || {
        std::fs::read_to_string(&stat)
            .ok()
            .and_then(|s| {
                s.rsplit(')')
                    .next()
                    .map(|rest| rest.trim_start().starts_with('T'))
            })
            .unwrap_or(false)
    };
    let began = Instant::now();
    while !stopped() {
        assert!(
            began.elapsed() < Duration::from_secs(10),
            "armd never stopped"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // What armd sent before it stopped is not an answer to the stall: drop it.
    let (_, _) = read_until(&socket, Duration::from_millis(200), |_| false);
    std::thread::sleep(Duration::from_millis(1500));
    daemon.signal(libc::SIGCONT);
    let mut first_after = None;
    let (after, told) = read_until(&socket, Duration::from_secs(10), |m| {
        if first_after.is_none() && (has_line(m, "WATCHDOG=1") || m.contains("not pinged")) {
            first_after = Some(m.to_string());
        }
        m.contains("STATUS=watchdog not pinged")
    });
    assert!(told, "the missed deadlines are told, not pinged: {after:?}");
    let first_after = first_after.unwrap();
    assert!(
        first_after.contains("not pinged"),
        "the first word after the stall is not a ping: {after:?}"
    );
    let (resumed, pinged) = read_until(&socket, Duration::from_secs(10), |m| {
        has_line(m, "WATCHDOG=1")
    });
    assert!(
        pinged,
        "the pings resume once the loop keeps its deadlines again: {resumed:?}"
    );

    daemon.signal(libc::SIGTERM);
    let (stopping, said) = read_until(&socket, Duration::from_secs(20), |m| {
        has_line(m, "STOPPING=1")
    });
    assert!(said, "STOPPING=1 on SIGTERM: {stopping:?}");
    let (status, _, err) = daemon.wait_with_output(Duration::from_secs(30));
    assert!(status.success(), "{err}");
}

#[test]
fn the_shipped_unit_files_pass_systemd_analyze_verify() {
    let analyze = debian_tool("systemd-analyze", "systemd");
    let units = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/systemd");
    let dir = tempfile::tempdir().unwrap();
    let bin = armd().parent().unwrap();
    let mut names = Vec::new();
    for name in ["armd.service", "armsim.service", "armhw.service"] {
        let text = std::fs::read_to_string(units.join(name)).unwrap();
        // verify checks that ExecStart's program exists: point it at this build's.
        let here = text.replace("/usr/local/bin/", &format!("{}/", bin.display()));
        assert_ne!(here, text, "{name} starts a program from /usr/local/bin");
        std::fs::write(dir.path().join(name), here).unwrap();
        names.push(format!("./{name}"));
    }
    // armhw is built beside armd by the workspace's test build.
    assert!(
        bin.join("armhw").exists() && bin.join("armsim").exists(),
        "precondition: the backends are built beside armd in {}",
        bin.display()
    );
    let out = Command::new(analyze)
        .arg("verify")
        .args(&names)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "systemd-analyze verify: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
