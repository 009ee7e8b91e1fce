//! `armctl jog` from a terminal's keys, over the real binaries: a pseudo-terminal
//! (Python's standard `pty`, tests/python/pty_keys.py) types as a person does: `1`
//! to pick joint 1, then `+` pressed and held (the press, the keyboard's repeat
//! delay, auto-repeats), then nothing, then `q`. Joint 1 moves up and no other joint
//! does; once the repeats stop the arm comes to rest on its own (no key is "released"
//! in a terminal without the kitty protocol: the hold window and the daemon's
//! deadman end it) and stays there until `q`; the screen showed the joints and the
//! nearest obstacle; armctl exits 0. Every telemetry row keeps the walk's invariants.
use inchworm_tests::python::run_stdlib_script;
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{armctl, joints, latest_run, text, Station, Telemetry};
use std::time::{Duration, Instant};

#[test]
fn held_keys_jog_one_joint_and_the_arm_rests_once_the_repeats_stop() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("jogkeys", "default", "default", out.path());
    let before = joints(&station.status(), "q_measured");

    // The press, a 500 ms repeat delay, 30 repeats a second for 1 s, then quiet.
    let mut script = vec![(0.3, "1".to_string()), (0.5, "+".to_string())];
    let mut t = 1.0;
    while t < 2.0 {
        script.push((t, "+".to_string()));
        t += 1.0 / 30.0;
    }
    script.push((6.0, "q".to_string()));
    let script_file = out.path().join("keys.json");
    std::fs::write(&script_file, serde_json::to_string(&script).unwrap()).unwrap();

    let instance = station.instance.clone();
    let script_path = script_file.to_string_lossy().to_string();
    let session = std::thread::spawn(move || {
        run_stdlib_script(
            "pty_keys.py",
            &[
                &script_path,
                "nearest obstacle",
                "--",
                &armctl().to_string_lossy(),
                "jog",
                "--instance",
                &instance,
            ],
            Duration::from_secs(120),
        )
    });
    let mut polls: Vec<(Instant, bool, Vec<f64>)> = Vec::new();
    while !session.is_finished() {
        let s = station.status();
        polls.push((
            Instant::now(),
            s["jog"]["active"] == true,
            joints(&s, "q_measured"),
        ));
        std::thread::sleep(Duration::from_millis(50));
    }
    let ended = Instant::now();
    let session = session.join().unwrap();
    let screen = text(&session.stdout);
    assert!(
        session.status.success(),
        "armctl jog failed: {screen}\n{}",
        text(&session.stderr)
    );
    assert!(screen.contains("jog joint 1"), "{screen}");
    assert!(
        screen.contains("q [") && screen.contains("nearest obstacle "),
        "{screen}"
    );
    assert!(screen.contains("jog ended: the arm holds at"), "{screen}");

    let after = &polls.last().expect("status polled").2;
    assert!(
        after[0] > before[0] + 0.01,
        "joint 1 did not move up: {before:?} -> {after:?}"
    );
    for j in 1..7 {
        assert!(
            (after[j] - before[j]).abs() < 1e-6,
            "joint {} moved: {before:?} -> {after:?}",
            j + 1
        );
    }
    assert!(polls.iter().any(|p| p.1), "no status showed the jog active");
    // `q` came 4 s after the last repeat: the arm rested, jog inactive, well before it.
    let quiet: Vec<_> = polls
        .iter()
        .filter(|p| ended.duration_since(p.0) > Duration::from_millis(300))
        .filter(|p| ended.duration_since(p.0) < Duration::from_millis(1_800))
        .collect();
    assert!(quiet.len() > 5, "too few polls before `q`: {}", quiet.len());
    for p in &quiet {
        assert!(!p.1, "a jog was still active before `q`");
        assert_eq!(&p.2, after, "the arm moved without a key held");
    }

    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "{stderr}");
    let t = Telemetry::read(&latest_run(out.path()).join("telemetry.csv"));
    let model = inchworm_kinematics::ArmModel::preset("default").unwrap();
    let world = inchworm_kinematics::World::preset("default").unwrap();
    let counts = assert_walk_invariants(&t, &model, &world, 1000.0);
    assert_eq!(
        (counts.latches, counts.unlatches),
        (0, 0),
        "a jog never latches or lets go"
    );
}
