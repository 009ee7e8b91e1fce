//! A drive fault on the hardware-driver stub, cleared by the user's reset:
//! armhw with an injected drive fault, armd, armctl, as three processes over
//! iceoryx2. The fault reaches armd as a backend fault (goals refused, status
//! names the drive), `armctl reset` goes through armd's setpoints to the
//! stub's fault-reset and enable sequence, and a step then succeeds.
use inchworm_kinematics::World;
use inchworm_tests::{armctl, armd, armhw, run, text, unique_instance, wait_for_daemon, Running};
use serde_json::Value;
use std::time::{Duration, Instant};

fn status(instance: &str) -> Value {
    let out = run(
        armctl(),
        &["status", "--json", "--instance", instance],
        Duration::from_secs(20),
    );
    assert!(out.status.success(), "status: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("status JSON")
}

fn wait_for(instance: &str, what: &str, limit: Duration, ok: impl Fn(&Value) -> bool) -> Value {
    let start = Instant::now();
    loop {
        let s = status(instance);
        if ok(&s) {
            return s;
        }
        assert!(start.elapsed() < limit, "no {what} within {limit:?}: {s:#}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_drive_fault_is_cleared_by_armctl_reset_and_a_step_then_succeeds() {
    let out = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let instance = unique_instance("hwreset");
    let _armhw = Running::spawn(
        "armhw",
        armhw(),
        &[
            "--instance",
            &instance,
            "--inject",
            "drive-fault:joint=3,at=6",
        ],
    );
    let out_dir = out.path().to_str().expect("utf-8 path");
    let daemon = Running::spawn(
        "armd",
        armd(),
        &[
            "--instance",
            &instance,
            "--out",
            out_dir,
            "--rt-priority",
            "0",
            "--no-mlock",
        ],
    );
    wait_for_daemon(&instance, Duration::from_secs(60));

    let faulted = wait_for(&instance, "drive fault", Duration::from_secs(30), |s| {
        s["fault"]["kind"] == "backend fault"
    });
    let detail = faulted["fault"]["detail"].as_str().unwrap();
    assert!(
        detail.contains("drive fault") && detail.contains("joint 3") && detail.contains("0xFF01"),
        "{detail}"
    );
    let drives = faulted["drives"]
        .as_array()
        .expect("the stub reports drives");
    assert_eq!(drives.len(), 7);
    assert_eq!(drives[2]["state"], "fault");
    assert_eq!(drives[2]["error_code"], "0xFF01");
    assert_eq!(drives[0]["state"], "quick stop active");

    // Goals are refused while the drive is faulted, naming the fault.
    let refused = run(
        armctl(),
        &["step", &world.bases[1].name, "--instance", &instance],
        Duration::from_secs(30),
    );
    assert!(!refused.status.success());
    assert!(
        text(&refused.stderr).contains("backend fault"),
        "{}",
        text(&refused.stderr)
    );

    let reset = run(
        armctl(),
        &["reset", "--instance", &instance],
        Duration::from_secs(30),
    );
    let said = text(&reset.stdout);
    assert!(
        reset.status.success(),
        "reset failed\nstdout:\n{said}\nstderr:\n{}",
        text(&reset.stderr)
    );
    assert!(
        said.contains("sent to the backend") && said.contains("cleared"),
        "{said}"
    );

    let healthy = status(&instance);
    assert_eq!(healthy["fault"], Value::Null, "{healthy:#}");
    for d in healthy["drives"].as_array().unwrap() {
        assert_eq!(d["state"], "operation enabled", "{healthy:#}");
        assert_eq!(d["error_code"], "0x0000");
    }
    // Enabled where the arm stopped: measured and commanded agree.
    let gap = healthy["q_commanded"]
        .as_array()
        .unwrap()
        .iter()
        .zip(healthy["q_measured"].as_array().unwrap())
        .map(|(c, m)| (c.as_f64().unwrap() - m.as_f64().unwrap()).abs())
        .fold(0.0, f64::max);
    assert!(gap < 1e-3, "commanded and measured differ by {gap} rad");

    let step = run(
        armctl(),
        &[
            "step",
            &world.bases[1].name,
            "--json",
            "--instance",
            &instance,
        ],
        Duration::from_secs(120),
    );
    assert!(
        step.status.success(),
        "step after reset failed\nstdout:\n{}\nstderr:\n{}",
        text(&step.stdout),
        text(&step.stderr)
    );
    let result: Value = serde_json::from_slice(&step.stdout).unwrap();
    assert_eq!(result["outcome"], "succeeded");

    daemon.signal(libc::SIGTERM);
    let (exit, _, stderr) = daemon.wait_with_output(Duration::from_secs(30));
    assert!(exit.success(), "armd exit {exit:?}: {stderr}");
}

#[test]
fn a_simulator_reports_no_drives() {
    let instance = unique_instance("nodrives");
    let _armsim = Running::spawn(
        "armsim",
        inchworm_tests::armsim(),
        &["--instance", &instance],
    );
    let out = tempfile::tempdir().unwrap();
    let daemon = Running::spawn(
        "armd",
        armd(),
        &[
            "--instance",
            &instance,
            "--out",
            out.path().to_str().unwrap(),
            "--rt-priority",
            "0",
            "--no-mlock",
        ],
    );
    wait_for_daemon(&instance, Duration::from_secs(60));
    let s = wait_for(&instance, "idle", Duration::from_secs(30), |s| {
        s["phase"] == "idle"
    });
    assert_eq!(s["drives"], Value::Null);
    let textual = run(
        armctl(),
        &["status", "--instance", &instance],
        Duration::from_secs(20),
    );
    assert!(
        text(&textual.stdout).contains("drives: none reported (this backend has no drives)"),
        "{}",
        text(&textual.stdout)
    );
    daemon.signal(libc::SIGTERM);
    let _ = daemon.wait_with_output(Duration::from_secs(30));
}
