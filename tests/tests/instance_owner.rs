//! Issue 8, part 5: one daemon and one backend per instance. A second one is refused at
//! start, before it opens a port or a file, naming the instance and the holder; a crashed
//! owner does not block the next.
use inchworm_tests::{text, wait_for_daemon, Station};
use std::time::Duration;

#[test]
fn a_second_daemon_is_refused_before_it_writes_anything() {
    let dir = tempfile::tempdir().unwrap();
    let station = Station::start("second_armd", "default", "default", &dir.path().join("out"));
    let second_out = dir.path().join("second");
    let second = station.spawn_armd(&second_out);
    let (code, _out, err) = second.wait_with_output(Duration::from_secs(30));
    assert!(!code.success());
    assert!(
        err.contains(&format!(
            "another daemon already serves instance `{}`",
            station.instance
        )) && err.contains("pid "),
        "{err}"
    );
    assert!(
        !second_out.exists(),
        "the refused daemon created {}",
        second_out.display()
    );
    // The first one is untouched and still walks.
    let out = station.armctl(&["step", "wall"], Duration::from_secs(180));
    assert!(out.status.success(), "{}", text(&out.stdout));
}

#[test]
fn a_second_backend_is_refused_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let station = Station::start("second_sim", "default", "default", &dir.path().join("out"));
    let second = station.spawn_armsim();
    let (code, _out, err) = second.wait_with_output(Duration::from_secs(30));
    assert!(!code.success());
    assert!(
        err.contains(&format!(
            "another backend already serves instance `{}`",
            station.instance
        )) && err.contains("armsim"),
        "{err}"
    );
}

#[test]
fn a_crashed_daemon_does_not_block_the_next() {
    let dir = tempfile::tempdir().unwrap();
    let mut station = Station::start(
        "crashed_armd",
        "default",
        "default",
        &dir.path().join("out"),
    );
    drop(station.armd.take()); // SIGKILL
    station.armd = Some(station.spawn_armd(&dir.path().join("out2")));
    wait_for_daemon(&station.instance, Duration::from_secs(60));
    let out = station.armctl(&["step", "wall"], Duration::from_secs(180));
    assert!(out.status.success(), "{}", text(&out.stdout));
}
