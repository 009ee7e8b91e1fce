//! The `armsim` binary: its command line, its errors, its signals.
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const ARMSIM: &str = env!("CARGO_BIN_EXE_armsim");

#[test]
fn help_lists_every_option() {
    let out = Command::new(ARMSIM)
        .arg("--help")
        .output()
        .expect("armsim runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for option in [
        "--instance",
        "--arm",
        "--world",
        "--backend",
        "--wait",
        "kinematic",
        "physics",
        "event",
        "poll",
    ] {
        assert!(text.contains(option), "--help mentions {option}:\n{text}");
    }
}

#[test]
fn an_unknown_world_is_a_clear_error_and_a_non_zero_exit() {
    let out = Command::new(ARMSIM)
        .args(["--world", "no-such-world"])
        .output()
        .expect("armsim runs");
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains("no-such-world"),
        "the error names the world: {text}"
    );
}

#[test]
fn list_backends_names_every_simulator_and_an_unknown_one_is_refused() {
    let out = Command::new(ARMSIM)
        .arg("--list-backends")
        .output()
        .expect("armsim runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("kinematic") && text.contains("physics"),
        "{text}"
    );
    let out = Command::new(ARMSIM)
        .args(["--backend", "hydraulic"])
        .output()
        .expect("armsim runs");
    assert!(!out.status.success());
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains("hydraulic") && text.contains("physics"),
        "the refusal names the value and the choices: {text}"
    );
}

#[test]
fn an_unknown_wait_mode_is_refused_by_the_command_line() {
    let out = Command::new(ARMSIM)
        .args(["--wait", "sometimes"])
        .output()
        .expect("armsim runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("sometimes"));
}

#[test]
fn sigterm_stops_armsim_cleanly_with_exit_zero() {
    let instance = format!("armsim-sigterm-{}", std::process::id());
    let mut child = Command::new(ARMSIM)
        .args(["--instance", &instance])
        .stderr(Stdio::piped())
        .spawn()
        .expect("armsim starts");
    let mut startup = String::new();
    BufReader::new(child.stderr.take().expect("stderr piped"))
        .read_line(&mut startup)
        .expect("startup line");
    assert!(
        startup.contains(&instance) && startup.contains("kinematic") && startup.contains("event"),
        "{startup}"
    );
    std::thread::sleep(std::time::Duration::from_millis(300));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let status = child.wait().expect("armsim exits");
    assert_eq!(status.code(), Some(0));
}
