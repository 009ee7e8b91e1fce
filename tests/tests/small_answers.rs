//! Small answers that were false or unclear, over the real binaries: a reset
//! with no fault, status while armd waits for its backend, a closed stdout
//! pipe, a base name too long for the wire, and another user's daemon.
use inchworm_tests::{armctl, text, Station};
use std::os::fd::FromRawFd;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn reset_without_a_fault_says_there_was_none() {
    let out_dir = tempfile::tempdir().unwrap();
    let station = Station::start("reset-no-fault", "default", "default", out_dir.path());
    let out = station.armctl(&["reset"], Duration::from_secs(30));
    let said = text(&out.stdout);
    println!("armctl reset: {said}");
    assert!(out.status.success(), "{said} {}", text(&out.stderr));
    assert!(said.contains("there was no fault"), "{said}");
    assert!(!said.contains("cleared"), "{said}");

    // A name one byte over the wire's limit is too long, not unknown, on every path.
    let long = "b".repeat(33);
    for args in [
        vec!["step", long.as_str()],
        vec!["plan", long.as_str()],
        vec!["route", long.as_str()],
        vec!["walk", "--to", long.as_str()],
    ] {
        let out = station.armctl(&args, Duration::from_secs(60));
        let all = format!("{}{}", text(&out.stdout), text(&out.stderr));
        println!("armctl {}: {}", args[0], all.trim());
        assert!(!out.status.success());
        assert!(
            all.contains("33 bytes, longer than the 32-byte limit"),
            "{all}"
        );
        assert!(!all.contains("unknown"), "{all}");
    }

    // `armctl status | head -1`: a reader that has gone away; no panic, no message.
    let mut fds = [0; 2];
    // SAFETY: pipe() fills two fds we own from here.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: closing the read end we own: every write to the pipe now fails.
    unsafe { libc::close(fds[0]) };
    // SAFETY: the write end is ours, handed to the child as its stdout.
    let write_end = unsafe { std::process::Stdio::from(std::fs::File::from_raw_fd(fds[1])) };
    let out = Command::new(armctl())
        .args(["status", "--instance", &station.instance])
        .stdout(write_end)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = text(&out.stderr);
    println!(
        "armctl status into a closed pipe: {:?}, stderr {err:?}",
        out.status
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn while_armd_waits_for_its_backend_status_claims_no_lost_backend() {
    let out_dir = tempfile::tempdir().unwrap();
    let station = Station::daemon_only("waiting-status", out_dir.path());
    let status = station.wait_status(Duration::from_secs(60), |s| {
        s["phase"] == "waiting-for-backend"
    });
    assert_eq!(status["backend"]["connected"], false, "{status}");
    assert!(status["backend"]["feedback_age_ms"].is_null(), "{status}");
    let out = station.armctl(&["status"], Duration::from_secs(20));
    let said = text(&out.stdout);
    println!("{said}");
    assert!(said.contains("backend: none yet"), "{said}");
    assert!(!said.contains("LOST") && !said.contains("ms ago"), "{said}");
    let out = station.armctl(&["step", "wall", "--no-wait"], Duration::from_secs(20));
    let said = format!("{}{}", text(&out.stdout), text(&out.stderr));
    println!("step while waiting: {}", said.trim());
    assert!(said.contains("armsim or armhw"), "{said}");
}

#[test]
fn another_users_status_says_the_daemons_files_are_not_theirs() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        panic!("this test runs as root (it runs armctl as nobody against root's daemon)");
    }
    let out_dir = tempfile::tempdir().unwrap();
    let station = Station::start("foreign-status", "default", "default", out_dir.path());
    let out = Command::new("runuser")
        .args(["-u", "nobody", "--"])
        .arg(armctl())
        .args(["status", "--instance", &station.instance])
        .output()
        .expect("runuser");
    let err = text(&out.stderr);
    println!("armctl status as nobody: {}", err.trim());
    assert!(!out.status.success());
    assert!(err.contains("belong to root, another user"), "{err}");
    assert!(!err.contains("InternalError"), "{err}");
}

#[test]
fn armhw_on_a_lossy_bus_retries_its_first_read_instead_of_exiting() {
    let out_dir = tempfile::tempdir().unwrap();
    let mut station = Station::with_backend(
        "lossy-enable",
        inchworm_tests::armhw(),
        &["--inject", "frame-loss:rate=0.5"],
        "default",
        out_dir.path(),
    );
    // armd's loop runs: armhw configured the drives and answers.
    let status = station.status();
    assert_eq!(status["backend"]["connected"], true, "{status}");
    let mut armhw = station.armsim.take().unwrap();
    let running = armhw.child.as_mut().unwrap().try_wait().unwrap().is_none();
    armhw.signal(libc::SIGTERM);
    let (_, _, err) = armhw.wait_with_output(Duration::from_secs(20));
    println!("armhw with frame-loss:rate=0.5: {}", err.trim());
    assert!(!err.contains("answered none"), "{err}");
    assert!(running, "armhw exited: {err}");
}
