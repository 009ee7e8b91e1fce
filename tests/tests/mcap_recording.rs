//! run.mcap read back by readers the project did not write (PyPI's `mcap` with
//! `mcap-ros2-support`, and `rosbags`, in a venv `tests/python/venv.sh` makes):
//! every message decodes, the joint states are the CSV's, the /tf chain puts
//! the far end where the telemetry does within 1e-6 m
//! (`tests/python/check_mcap.py`). Then the same for `armctl record-convert`
//! on the run folder without its run.mcap.
//!
//! The venv is made on first use (pip from PyPI, once per target folder). Each
//! part prints how long it took; nothing here asserts a time.
use inchworm_tests::{armctl, python, run, run_demo, text};
use std::time::{Duration, Instant};

/// The default demo (two steps, about 10k rows) reads back in about 5 s.
const CHECK_LIMIT: Duration = Duration::from_secs(300);

fn check(dir: &std::path::Path, extra: &[&str]) -> String {
    let mut args = vec![dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = python::run_script("check_mcap.py", &args, CHECK_LIMIT);
    assert!(
        out.status.success(),
        "check_mcap.py refused {}:\n{}{}",
        dir.display(),
        text(&out.stdout),
        text(&out.stderr)
    );
    let line = text(&out.stdout);
    eprintln!("{}", line.trim());
    line
}

#[test]
fn a_demo_run_writes_a_recording_the_independent_readers_accept() {
    let started = Instant::now();
    python::venv_python();
    eprintln!("venv ready in {:.1} s", started.elapsed().as_secs_f64());
    let started = Instant::now();
    let demo = run_demo("mcap_recording", &[]);
    eprintln!("demo ran in {:.1} s", started.elapsed().as_secs_f64());
    assert!(
        demo.out.status.success(),
        "demo failed:\n{}",
        text(&demo.out.stderr)
    );
    let recording = demo.run_dir.join("run.mcap");
    assert!(recording.exists(), "no {}", recording.display());
    let started = Instant::now();
    let live = check(&demo.run_dir, &["--expect-goals"]);
    eprintln!("read back in {:.1} s", started.elapsed().as_secs_f64());

    // An older run folder: no run.mcap; record-convert makes one from the CSV.
    std::fs::remove_file(&recording).unwrap();
    let started = Instant::now();
    let out = run(
        armctl(),
        &["record-convert", demo.run_dir.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert!(
        out.status.success(),
        "record-convert failed:\n{}",
        text(&out.stderr)
    );
    assert!(
        text(&out.stdout).starts_with("recording: "),
        "{}",
        text(&out.stdout)
    );
    eprintln!("converted in {:.1} s", started.elapsed().as_secs_f64());
    let converted = check(&demo.run_dir, &[]);
    // The same joint states either way (the CSV's rows).
    let states = |line: &str| {
        line.split(", ")
            .find(|p| p.ends_with("joint states equal to the CSV"))
            .map(str::to_string)
    };
    assert_eq!(states(&live), states(&converted));
}
