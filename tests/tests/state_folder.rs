//! The state folder (locks, stance record) over the real binaries: a folder that
//! is a symlink or another user's is refused by armd and armsim, naming it and its
//! owner; a stance record changed by hand refuses armd's start, naming the record
//! and the check; the untouched record is adopted and said so.
use inchworm_protocol::STATE_DIR_VARIABLE;
use inchworm_tests::{armd, armsim, unique_instance, Running, Station, UNPRIVILEGED_ARMD_FLAGS};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

/// `program` with the state folder at `state`, run to its exit; (success, stderr).
fn run_with_state(
    name: &str,
    program: &Path,
    state: &Path,
    instance: &str,
    out: &Path,
) -> (bool, String) {
    let mut args = vec!["--instance", instance];
    if name == "armd" {
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(UNPRIVILEGED_ARMD_FLAGS);
    }
    let child = Command::new(program)
        .args(&args)
        .env(STATE_DIR_VARIABLE, state)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let running = Running {
        child: Some(child),
        name: name.to_string(),
    };
    let (status, _, err) = running.wait_with_output(Duration::from_secs(30));
    (status.success(), err)
}

#[test]
fn a_state_folder_that_is_a_symlink_or_another_users_is_refused_by_armd_and_armsim() {
    let tmp = tempfile::tempdir().unwrap();
    let real = tmp.path().join("planted");
    std::fs::create_dir(&real).unwrap();
    let victim = tmp.path().join("victim");
    std::fs::write(&victim, "precious").unwrap();
    let link = tmp.path().join("link-state");
    std::os::unix::fs::symlink(&real, &link).unwrap();

    // Another user's folder, with a lock "file" that points at a file of ours.
    let foreign = tmp.path().join("foreign-state");
    std::fs::create_dir(&foreign).unwrap();
    let instance = unique_instance("state-folder");
    for role in ["daemon", "backend"] {
        std::os::unix::fs::symlink(&victim, foreign.join(format!("{instance}.{role}.lock")))
            .unwrap();
    }
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let owner = if root {
        let path = std::ffi::CString::new(foreign.to_str().unwrap()).unwrap();
        // SAFETY: chown on a path we made; 65534 is nobody.
        assert_eq!(unsafe { libc::chown(path.as_ptr(), 65534, 65534) }, 0);
        "nobody"
    } else {
        // Not root: a folder root owns shows the same refusal.
        "root"
    };
    let foreign_dir = if root { foreign.clone() } else { "/".into() };

    for (name, program) in [("armd", armd()), ("armsim", armsim())] {
        let (ok, err) = run_with_state(name, program, &link, &instance, tmp.path());
        println!("{name}, symlinked folder: {}", err.trim());
        assert!(!ok, "{name} started with a symlinked state folder");
        assert!(
            err.contains("is a symlink") && err.contains(link.to_str().unwrap()),
            "{err}"
        );

        let (ok, err) = run_with_state(name, program, &foreign_dir, &instance, tmp.path());
        println!("{name}, {owner}'s folder: {}", err.trim());
        assert!(!ok, "{name} started with {owner}'s state folder");
        assert!(err.contains(&format!("belongs to {owner}")), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert_eq!(
        std::fs::read_dir(&real).unwrap().count(),
        0,
        "written through the link"
    );
}

#[test]
fn a_tampered_stance_record_refuses_the_start_and_the_untouched_one_is_adopted() {
    let out_dir = tempfile::tempdir().unwrap();
    let mut station = Station::start("stance-tamper", "default", "default", out_dir.path());
    let record =
        inchworm_protocol::default_location().join(format!("{}.stance.json", station.instance));
    let started = std::time::Instant::now();
    while !record.exists() {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "armd wrote no record at {}",
            record.display()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(300));
    let armd = station.armd.take().unwrap();
    armd.signal(libc::SIGKILL);
    let _ = armd.wait_with_output(Duration::from_secs(10));
    let original = std::fs::read_to_string(&record).unwrap();

    // One radian more roll, as in the report; then a roll of 1e308.
    let mut file: serde_json::Value = serde_json::from_str(&original).unwrap();
    let roll = file["record"]["support_roll"].as_f64().unwrap();
    for tampered_roll in [roll + 1.0, 1e308] {
        file["record"]["support_roll"] = serde_json::json!(tampered_roll);
        std::fs::write(&record, file.to_string()).unwrap();
        let (status, _, err) = station
            .spawn_armd(out_dir.path())
            .wait_with_output(Duration::from_secs(60));
        println!("armd with roll {tampered_roll:e}: {}", err.trim());
        assert!(!status.success(), "armd adopted a tampered record");
        assert!(
            err.contains(record.to_str().unwrap()),
            "the record is not named: {err}"
        );
        assert!(
            err.contains("fails its checksum"),
            "the check is not named: {err}"
        );
    }

    std::fs::write(&record, &original).unwrap();
    let armd = station.spawn_armd(out_dir.path());
    station.armd = Some(armd);
    let status = station.wait_status(Duration::from_secs(60), |s| s["phase"] == "idle");
    let said = status["stance_adopted"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    println!("status: {said}");
    assert!(
        said.starts_with("stance adopted from the record of 20"),
        "{status}"
    );
    let text = station.armctl(&["status"], Duration::from_secs(20));
    assert!(
        inchworm_tests::text(&text.stdout).contains("stance adopted from the record of"),
        "{}",
        inchworm_tests::text(&text.stdout)
    );

    let (status, err) = station.terminate_daemon();
    assert!(status.success(), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains("stance adopted from the record of"))
        .unwrap_or_else(|| panic!("adoption not announced: {err}"));
    println!("{line}");
}
