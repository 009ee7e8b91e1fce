//! armgw refuses to start on a configuration that would let the wrong console in, and
//! says why; over plain TCP it starts only when asked, with a warning. The real binary.
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn armgw(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armgw"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("armgw runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A folder with the three files armgw wants, `missing` left out (their contents are
/// not read before the roles and the files are checked).
fn tls_dir(root: &Path, missing: Option<&str>) -> String {
    let dir = root.join("tls");
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["ca.pem", "cert.pem", "key.pem"] {
        if Some(name) != missing {
            std::fs::write(dir.join(name), "not a certificate").unwrap();
        }
    }
    dir.display().to_string()
}

fn roles(root: &Path, text: &str) -> String {
    let path = root.join("roles.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn without_tls_or_the_plaintext_flag_armgw_does_not_start() {
    let out = armgw(&["--listen", "tls/127.0.0.1:7447"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("--tls-dir <DIR>") && err.contains("--roles <FILE>"),
        "{err}"
    );
}

#[test]
fn a_plain_tcp_locator_needs_the_flag_that_asks_for_it() {
    let root = tempfile::tempdir().unwrap();
    let dir = tls_dir(root.path(), None);
    let file = roles(root.path(), "operator = [\"ground-operator\"]\n");
    let out = armgw(&[
        "--listen",
        "tcp/127.0.0.1:7447",
        "--tls-dir",
        &dir,
        "--roles",
        &file,
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("locator `tcp/127.0.0.1:7447` is plain TCP: give --plaintext"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_roles_file_that_gives_a_name_two_roles_or_none_at_all_is_refused() {
    let root = tempfile::tempdir().unwrap();
    let dir = tls_dir(root.path(), None);
    for (text, said) in [
        (
            "monitor = [\"crew\"]\nsafety = [\"crew\"]\n",
            "names `crew` both as monitor and as safety: a certificate has one role",
        ),
        ("operator = [\"\"]\n", "has an empty name under operator"),
        ("", "names no certificate at all"),
        ("admin = [\"root\"]\n", "is not valid"),
    ] {
        let file = roles(root.path(), text);
        let out = armgw(&["--tls-dir", &dir, "--roles", &file]);
        assert_eq!(out.status.code(), Some(1), "{text:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(said), "{text:?}: {}", stderr(&out));
    }
    let out = armgw(&["--tls-dir", &dir, "--roles", "/nonexistent/roles.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("cannot read the roles file /nonexistent/roles.toml"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_missing_key_is_named() {
    let root = tempfile::tempdir().unwrap();
    let dir = tls_dir(root.path(), Some("key.pem"));
    let file = roles(root.path(), "operator = [\"ground-operator\"]\n");
    let out = armgw(&["--tls-dir", &dir, "--roles", &file]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("key.pem is missing: this end's private key"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn over_plain_tcp_armgw_starts_only_when_asked_and_warns() {
    let instance = format!("armgw-start-{}", std::process::id());
    let mut child = Command::new(env!("CARGO_BIN_EXE_armgw"))
        .args([
            "--instance",
            &instance,
            "--listen",
            "tcp/127.0.0.1:0",
            "--plaintext",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("armgw starts");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let start = Instant::now();
    let mut said = Vec::new();
    while start.elapsed() < Duration::from_secs(60) {
        let Some(Ok(line)) = lines.next() else { break };
        let serving = line.starts_with("armgw: instance ");
        said.push(line);
        if serving {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        said.iter()
            .any(|l| l.starts_with("armgw: WARNING: --plaintext:")
                && l.contains("neither encrypted nor authenticated")
                && l.contains("role monitor")),
        "{said:?}"
    );
    assert!(
        said.iter().any(|l| l.contains("(plaintext)")),
        "it served: {said:?}"
    );
}
