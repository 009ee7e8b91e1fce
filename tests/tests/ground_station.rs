//! The ground station over real networking: two network namespaces joined by a veth
//! pair (the arm's host with armsim, armd and armgw; the ground with armctl), made by
//! the test (`tests/src/ground.rs`; two loopback addresses where namespaces cannot be
//! made, and then the link-cut test cannot run and fails saying so).
use inchworm_kinematics::World;
use inchworm_tests::ground::{make_certs, probe, ArmHost};
use inchworm_tests::{stdout_json, text, Running};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::time::{Duration, Instant};

const GOAL_LIMIT: Duration = Duration::from_secs(240);

/// A goal's text line with the base names and the seconds taken out.
fn shape(line: &str, bases: &[&str]) -> String {
    let mut s = line.trim().to_string();
    for b in bases {
        s = s.replace(b, "BASE");
    }
    s.split(' ')
        .map(|w| if w.parse::<f64>().is_ok() { "N" } else { w })
        .collect::<Vec<_>>()
        .join(" ")
}

fn wait_for_exit(p: Running, limit: Duration) -> (std::process::ExitStatus, String, String) {
    p.wait_with_output(limit)
}

#[test]
fn from_the_ground_status_walk_roles_stop_and_identity() {
    let arm = ArmHost::start("gs-walk");
    let world = World::preset("default").unwrap();
    let (b1, b2) = (world.bases[1].name.as_str(), world.bases[2].name.as_str());

    // The status on the ground is the daemon's, current.
    let out = arm.ground("operator", &["status", "--json"], Duration::from_secs(30));
    assert!(out.status.success(), "ground status: {}", text(&out.stderr));
    let ground = stdout_json(&out);
    let local = arm.local_status();
    for key in [
        "phase",
        "support_base",
        "latched",
        "latched_base",
        "daemon_incarnation",
    ] {
        assert_eq!(ground[key], local[key], "{key}");
    }
    assert_eq!(ground["stale"], false, "{ground}");
    let text_status = arm.ground("monitor", &["status"], Duration::from_secs(30));
    assert!(
        text_status.status.success(),
        "{}",
        text(&text_status.stderr)
    );
    assert!(!text(&text_status.stdout).contains("STALE"));

    // A monitor may not send a goal, a safety console neither; nothing moves.
    let before = arm.local_status();
    for role in ["monitor", "safety"] {
        let out = arm.ground(role, &["step", b1], Duration::from_secs(60));
        assert_eq!(out.status.code(), Some(1), "{role}: {}", text(&out.stderr));
        let err = text(&out.stderr);
        assert!(
            err.contains(&format!(
                "step needs role operator; this certificate has role {role}"
            )),
            "{role}: {err}"
        );
    }
    let after = arm.local_status();
    assert_eq!(after["last_goal"], before["last_goal"]);
    assert_eq!(after["goal"]["active"], false);

    // A safety console's stop takes effect during an operator's goal.
    let mut walker = arm.spawn_ground("operator walk", "operator", &["walk", b1, b2]);
    arm.wait_local_during(&mut walker, Duration::from_secs(120), |s| {
        s["goal"]["active"] == true && s["goal"]["step_progress"].as_f64().unwrap_or(0.0) > 0.05
    });
    let stop = arm.ground("safety", &["stop"], Duration::from_secs(30));
    assert!(stop.status.success(), "safety stop: {}", text(&stop.stderr));
    assert!(text(&stop.stdout).contains("stop sent"));
    let (status, out, err) = wait_for_exit(walker, GOAL_LIMIT);
    assert_eq!(status.code(), Some(1), "stdout {out}\nstderr {err}");
    assert!(
        out.contains("stopped by request"),
        "stdout {out}\nstderr {err}"
    );
    let stopped = arm.wait_local(Duration::from_secs(30), |s| s["goal"]["active"] == false);
    assert_eq!(stopped["last_goal"]["outcome"], "aborted");

    // The walk from the ground succeeds, with the same output as the local walk; a
    // monitor on the ground hears its events.
    let monitor = arm.certs.path().join("monitor");
    let mut events = arm.hosts.spawn_on_ground(
        "events",
        probe(),
        &[
            "events",
            "--instance",
            &arm.instance,
            "--connect",
            &arm.locator,
            "--tls-dir",
            monitor.to_str().unwrap(),
            "--seconds",
            "240",
            "--until",
            "goal_finished",
        ],
    );
    let mut ready = String::new();
    BufReader::new(events.child.as_mut().unwrap().stderr.as_mut().unwrap())
        .read_line(&mut ready)
        .unwrap();
    assert!(ready.contains("watching events"), "{ready}");
    // A step releases the free end first if it is latched (as after a step), then
    // latches it on the new base.
    let both_latched = arm.local_status()["latched"] == serde_json::json!([true, true]);
    let ground_walk = arm.ground("operator", &["walk", b1], GOAL_LIMIT);
    let (status, out, err) = events.wait_with_output(Duration::from_secs(60));
    assert!(status.success(), "events: {err}");
    let names: Vec<String> = serde_json::from_str(out.trim()).unwrap();
    let expected: &[&str] = if both_latched {
        &["unlatched", "latched", "goal_finished"]
    } else {
        &["latched", "goal_finished"]
    };
    assert_eq!(names, expected, "events heard on the ground");
    assert!(
        ground_walk.status.success(),
        "ground walk\nstdout:\n{}\nstderr:\n{}",
        text(&ground_walk.stdout),
        text(&ground_walk.stderr)
    );
    let local_walk = arm.local(&["walk", b2], GOAL_LIMIT);
    assert!(
        local_walk.status.success(),
        "local walk: {}",
        text(&local_walk.stderr)
    );
    let g = text(&ground_walk.stdout);
    let l = text(&local_walk.stdout);
    assert!(g.contains(&format!("walk {b1}: succeeded in ")), "{g}");
    assert_eq!(shape(&g, &[b1, b2]), shape(&l, &[b1, b2]));
    let s = arm.local_status();
    assert_eq!(s["support_base"], b2);

    // The live view on the ground: its status stream carries the daemon's ticks.
    let view_args = arm.ground_args("monitor", &["view", "--port", "0"]);
    let view_args: Vec<&str> = view_args.iter().map(String::as_str).collect();
    let mut view = arm
        .hosts
        .spawn_on_ground("ground view", inchworm_tests::armctl(), &view_args);
    let url = inchworm_tests::live_view::printed_url(&mut view, "http://");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("python/sse_events.py");
    let events = arm.hosts.run_on_ground(
        std::path::Path::new("python3"),
        &[script.to_str().unwrap(), &format!("{url}status"), "20"],
        Duration::from_secs(60),
    );
    drop(view);
    assert!(events.status.success(), "{}", text(&events.stderr));
    let events: Vec<Value> = serde_json::from_slice(&events.stdout).unwrap();
    let ticks: Vec<u64> = events.iter().map(|e| e["tick"].as_u64().unwrap()).collect();
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "{ticks:?}");
    assert!(ticks[19] <= arm.local_status()["tick"].as_u64().unwrap());

    // A silent daemon (SIGSTOP): the ground shows its last status as stale, never as now.
    let armd = arm.armd.as_ref().unwrap();
    armd.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(1500));
    let silent = arm.ground("monitor", &["status", "--json"], Duration::from_secs(30));
    let silent_text = arm.ground("monitor", &["status"], Duration::from_secs(30));
    armd.signal(libc::SIGCONT);
    assert!(silent.status.success(), "{}", text(&silent.stderr));
    let silent = stdout_json(&silent);
    assert_eq!(silent["stale"], true, "{silent}");
    assert!(silent["age_s"].as_f64().unwrap() > 1.0, "{silent}");
    assert!(
        text(&silent_text.stdout).starts_with("STALE: this status is "),
        "{}",
        text(&silent_text.stdout)
    );
    let back = arm.wait_local(Duration::from_secs(30), |s| s["phase"] == "idle");
    let fresh = stdout_json(&arm.ground("monitor", &["status", "--json"], Duration::from_secs(30)));
    assert_eq!(fresh["stale"], false, "{fresh}");
    assert!(fresh["tick"].as_u64() >= back["tick"].as_u64(), "{fresh}");

    // The emergency stop: a safety console may, a monitor may not; its release is
    // the operator's. The arm is at rest, braked, then released and reset.
    let refused = arm.ground("monitor", &["estop"], Duration::from_secs(30));
    assert_eq!(refused.status.code(), Some(1));
    assert!(
        text(&refused.stderr)
            .contains("estop needs role operator or safety; this certificate has role monitor"),
        "{}",
        text(&refused.stderr)
    );
    let braked = arm.ground("safety", &["estop"], Duration::from_secs(60));
    assert!(
        braked.status.success(),
        "safety estop: {}",
        text(&braked.stderr)
    );
    assert!(
        text(&braked.stdout).contains("the arm is at rest and braked"),
        "{}",
        text(&braked.stdout)
    );
    assert_eq!(arm.local_status()["estop"]["state"], "braked");
    let release = arm.ground("safety", &["estop", "--release"], Duration::from_secs(30));
    assert_eq!(release.status.code(), Some(1));
    assert!(
        text(&release.stderr)
            .contains("estop --release needs role operator; this certificate has role safety"),
        "{}",
        text(&release.stderr)
    );
    let release = arm.ground("operator", &["estop", "--release"], Duration::from_secs(30));
    assert!(release.status.success(), "{}", text(&release.stderr));
    let reset = arm.ground("operator", &["reset"], Duration::from_secs(60));
    assert!(reset.status.success(), "{}", text(&reset.stderr));
    let cleared = arm.local_status();
    assert_eq!(cleared["estop"]["state"], "clear", "{cleared}");
    assert_eq!(cleared["estop"]["brakes_engaged"], false, "{cleared}");

    // A certificate from another CA is never connected.
    let stranger = tempfile::tempdir().unwrap();
    make_certs(stranger.path(), &arm.hosts.arm_addr);
    let mut args = arm.ground_args("operator", &["status"]);
    let dir = args.iter().position(|a| a == "--tls-dir").unwrap() + 1;
    args[dir] = stranger.path().join("operator").display().to_string();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = arm
        .hosts
        .run_on_ground(inchworm_tests::armctl(), &args, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stdout));
    assert!(
        text(&out.stderr).contains("cannot connect to armgw"),
        "{}",
        text(&out.stderr)
    );

    // A plain TCP locator needs the flag that asks for it.
    let plain = format!("tcp/{}:7447", arm.hosts.arm_addr);
    let out = arm.hosts.run_on_ground(
        inchworm_tests::armctl(),
        &["status", "--connect", &plain, "--tls-dir", "/nonexistent"],
        Duration::from_secs(30),
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("is plain TCP: give --plaintext"), "{err}");
}

#[test]
fn a_link_cut_mid_step_leaves_the_step_to_the_arm_and_the_client_reports_loss_then_outcome() {
    let arm = ArmHost::start("gs-cut");
    assert!(
        arm.hosts.has_namespaces(),
        "the link cut needs network namespaces (ip netns, as root)"
    );
    let world = World::preset("default").unwrap();
    let b1 = world.bases[1].name.as_str();
    let mut walker = arm.spawn_ground("operator step", "operator", &["step", b1]);
    let running = arm.wait_local_during(&mut walker, Duration::from_secs(120), |s| {
        s["goal"]["active"] == true && s["goal"]["step_progress"].as_f64().unwrap_or(0.0) > 0.02
    });
    let goal = running["goal"]["id"].as_u64().unwrap();
    arm.hosts.set_link(false);
    let cut_at = Instant::now();
    // The step goes on and ends on the arm while the link is down.
    let done = arm.wait_local(Duration::from_secs(120), |s| s["goal"]["active"] == false);
    assert_eq!(done["last_goal"]["id"], goal);
    assert_eq!(done["last_goal"]["outcome"], "succeeded", "{done}");
    // Down long enough for the client to notice (2 s) and for zenoh's lease to expire.
    while cut_at.elapsed() < Duration::from_secs(6) {
        std::thread::sleep(Duration::from_millis(100));
    }
    arm.hosts.set_link(true);
    let (status, out, err) = wait_for_exit(walker, GOAL_LIMIT);
    assert!(
        err.contains(&format!("link lost; goal {goal} still running on the arm")),
        "stderr {err}"
    );
    assert!(
        out.contains(&format!("step to {b1}: succeeded")),
        "stdout {out}\nstderr {err}"
    );
    assert!(status.success(), "stdout {out}\nstderr {err}");
    let after = arm.ground("monitor", &["status", "--json"], Duration::from_secs(30));
    assert!(after.status.success(), "{}", text(&after.stderr));
    let after = stdout_json(&after);
    assert_eq!(after["last_goal"]["id"], goal);
    assert_eq!(after["last_goal"]["outcome"], "succeeded");
    assert_eq!(after["stale"], false);
}

fn missed(arm: &ArmHost) -> (u64, u64) {
    let s = arm.local_status();
    (
        s["missed_deadlines"].as_u64().unwrap(),
        s["tick"].as_u64().unwrap(),
    )
}

/// Missed deadlines and ticks over `window`.
fn missed_over(arm: &ArmHost, window: Duration) -> (u64, u64) {
    let (m0, t0) = missed(arm);
    std::thread::sleep(window);
    let (m1, t1) = missed(arm);
    (m1 - m0, t1 - t0)
}

fn ground_watchers(arm: &ArmHost, n: usize, seconds: f64) -> Vec<Running> {
    let dir = arm.certs.path().join("monitor");
    (0..n)
        .map(|i| {
            arm.hosts.spawn_on_ground(
                &format!("watcher {i}"),
                probe(),
                &[
                    "ground",
                    "--instance",
                    &arm.instance,
                    "--connect",
                    &arm.locator,
                    "--tls-dir",
                    dir.to_str().unwrap(),
                    "--seconds",
                    &seconds.to_string(),
                ],
            )
        })
        .collect()
}

#[test]
fn twenty_ground_watchers_leave_the_loop_alone() {
    let arm = ArmHost::start_realtime("gs-load", 50);
    let window = Duration::from_secs(8);
    let (none_missed, none_ticks) = missed_over(&arm, window);
    let watchers = ground_watchers(&arm, 20, window.as_secs_f64() + 6.0);
    std::thread::sleep(Duration::from_secs(3)); // all connected and watching
    let (load_missed, load_ticks) = missed_over(&arm, window);
    let mut counts = Vec::new();
    for w in watchers {
        let (status, out, err) = w.wait_with_output(Duration::from_secs(60));
        assert!(status.success(), "watcher: {err}");
        let v: Value = serde_json::from_str(out.trim()).expect("probe JSON");
        counts.push(v["count"].as_u64().unwrap());
    }
    println!(
        "missed deadlines over {:.0} s: none watching {none_missed} of {none_ticks} ticks; 20 ground watchers {load_missed} of {load_ticks} ticks (statuses seen per watcher: min {}, max {})",
        window.as_secs_f64(),
        counts.iter().min().unwrap(),
        counts.iter().max().unwrap()
    );
    // Every watcher saw the status flow (100 a second, over at least the window).
    assert!(
        counts
            .iter()
            .all(|c| *c as f64 > 50.0 * window.as_secs_f64()),
        "{counts:?}"
    );
    // The loop does not know the watchers exist: armgw is one iceoryx2 subscriber
    // however many watch. Allow the noise of a loaded machine, no more: 0.5 % of the
    // window's ticks beyond what it missed with none.
    let allowance = none_missed + load_ticks / 200;
    assert!(
        load_missed <= allowance,
        "20 watchers: {load_missed} missed of {load_ticks}; none: {none_missed} of {none_ticks}"
    );
}

/// Figures, not a test: status age at the ground (through armgw) against the same
/// figure on the arm's host, in the same run, with 0 to 100 ms added to what armgw
/// sends (tc netem where the kernel has it, else armgw-probe's delaying relay).
/// `cargo test --workspace --locked --test ground_station -- --ignored --nocapture`
#[test]
#[ignore = "prints figures: run with --ignored --nocapture"]
fn status_age_figures() {
    let arm = ArmHost::start_realtime("gs-age", 50);
    let dir = arm.certs.path().join("monitor");
    let seconds = "6";
    println!("delay_ms via side count p50_ms p99_ms max_ms");
    // With no netem, the relay's own cost shows in its 0 ms row.
    let relay_zero = arm.hosts.netem_delay(1).is_err();
    let _ = arm.hosts.netem_delay(0);
    let mut rows = vec![(0u32, false)];
    if relay_zero {
        rows.push((0, true));
    }
    rows.extend([(25, false), (50, false), (100, false)]);
    for (delay, zero_relay) in rows {
        let (locator, relay, via) = if zero_relay {
            let (l, r) = arm.relay(0);
            (l, Some(r), "relay")
        } else {
            arm.delayed(delay)
        };
        let local = arm.hosts.spawn_on_arm(
            "local probe",
            probe(),
            &["local", "--instance", &arm.instance, "--seconds", seconds],
        );
        let ground = arm.hosts.spawn_on_ground(
            "ground probe",
            probe(),
            &[
                "ground",
                "--instance",
                &arm.instance,
                "--connect",
                &locator,
                "--tls-dir",
                dir.to_str().unwrap(),
                "--seconds",
                seconds,
            ],
        );
        for p in [local, ground] {
            let (status, out, err) = p.wait_with_output(Duration::from_secs(60));
            assert!(status.success(), "probe: {err}");
            let v: Value = serde_json::from_str(out.trim()).unwrap();
            println!(
                "{delay} {via} {} {} {:.2} {:.2} {:.2}",
                v["side"].as_str().unwrap(),
                v["count"],
                v["p50_ms"].as_f64().unwrap_or(f64::NAN),
                v["p99_ms"].as_f64().unwrap_or(f64::NAN),
                v["max_ms"].as_f64().unwrap_or(f64::NAN)
            );
        }
        drop(relay);
        if via == "netem" {
            let _ = arm.hosts.netem_delay(0);
        }
    }
}
