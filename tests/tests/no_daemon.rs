//! armsim on its own: refusals and quiet start-up.
use inchworm_tests::{run, text, unique_instance};
use std::time::Duration;

#[test]
fn armsim_refuses_a_home_outside_the_arms_limits_and_says_nothing_of_iceoryx2() {
    let dir = tempfile::tempdir().unwrap();
    let world = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/worlds/default.toml"),
    )
    .unwrap()
    .replace("home = [0.0, 0.3, 0.6,", "home = [0.0, 0.3, 6.0,");
    let path = dir.path().join("home.toml");
    std::fs::write(&path, world).unwrap();
    let out = run(
        inchworm_tests::armsim(),
        &[
            "--instance",
            &unique_instance("home"),
            "--world",
            path.to_str().unwrap(),
        ],
        Duration::from_secs(30),
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("home joint 3 = 6 rad is outside arm `default`'s limits -4.71..4.71 rad"),
        "{stderr}"
    );
    assert!(!stderr.contains("[W]"), "{stderr}");
}

#[test]
fn armsim_starts_without_iceoryx2_warnings_unless_verbose() {
    let armsim = inchworm_tests::Running::spawn(
        "armsim",
        inchworm_tests::armsim(),
        &["--instance", &unique_instance("quiet")],
    );
    std::thread::sleep(Duration::from_millis(1500));
    armsim.signal(libc::SIGTERM);
    let (status, _out, stderr) = armsim.wait_with_output(Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    assert!(stderr.contains("armsim"), "{stderr}");
    assert!(!stderr.contains("[W]"), "iceoryx2 spoke: {stderr}");
}
