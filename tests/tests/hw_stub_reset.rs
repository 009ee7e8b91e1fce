//! A drive fault on the hardware-driver stub, cleared by the user's reset:
//! armhw with an injected drive fault, armd, armctl, as three processes over
//! iceoryx2. The fault reaches armd as a backend fault (goals refused, status
//! names the drive), `armctl reset` goes through armd's setpoints to the
//! stub's fault-reset and enable sequence, and a step then succeeds.
use inchworm_kinematics::World;
use inchworm_tests::fault_checks::assert_refused_for_fault;
use inchworm_tests::{armhw, armsim, text, tracking_gap, Station};
use serde_json::Value;
use std::time::Duration;

#[test]
fn a_drive_fault_is_cleared_by_armctl_reset_and_a_step_then_succeeds() {
    let out = tempfile::tempdir().unwrap();
    let world = World::preset("default").unwrap();
    let mut station = Station::with_backend(
        "hwreset",
        armhw(),
        &["--inject", "drive-fault:joint=3,at=6"],
        "default",
        out.path(),
    );

    let faulted = station.wait_status(Duration::from_secs(30), |s| {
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
    assert_refused_for_fault(&station, &world.bases[1].name, "backend fault");

    let reset = station.armctl(&["reset"], Duration::from_secs(30));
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

    let healthy = station.status();
    assert_eq!(healthy["fault"], Value::Null, "{healthy:#}");
    for d in healthy["drives"].as_array().unwrap() {
        assert_eq!(d["state"], "operation enabled", "{healthy:#}");
        assert_eq!(d["error_code"], "0x0000");
    }
    // Enabled where the arm stopped: measured and commanded agree.
    let gap = tracking_gap(&healthy);
    assert!(gap < 1e-3, "commanded and measured differ by {gap} rad");

    let step = station.armctl(
        &["step", &world.bases[1].name, "--json"],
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

    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "armd exit {exit:?}: {stderr}");
}

#[test]
fn a_simulator_reports_no_drives() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::with_backend("nodrives", armsim(), &[], "default", out.path());
    let s = station.wait_status(Duration::from_secs(30), |s| s["phase"] == "idle");
    assert_eq!(s["drives"], Value::Null);
    let textual = station.armctl(&["status"], Duration::from_secs(20));
    assert!(
        text(&textual.stdout).contains("drives: none reported (this backend has no drives)"),
        "{}",
        text(&textual.stdout)
    );
    let _ = station.terminate_daemon();
}
