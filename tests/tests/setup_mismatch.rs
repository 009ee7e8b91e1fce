//! Issue 8, part 6: a daemon and a backend with different arms or worlds refuse to run at
//! connect, saying which part differs.
use inchworm_kinematics::World;
use inchworm_tests::{armsim, spawn_armd, world_toml, Running};
use std::time::Duration;

fn daemon_refuses(test: &str, sim_args: &[&str], expected: &str) {
    let instance = inchworm_tests::unique_instance(test);
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["--instance", instance.as_str()];
    args.extend(sim_args);
    let _sim = Running::spawn("armsim", armsim(), &args);
    let daemon = spawn_armd(&instance, "default", &dir.path().join("out"));
    let (code, _out, err) = daemon.wait_with_output(Duration::from_secs(60));
    assert!(!code.success());
    assert!(err.contains(expected), "{err}");
}

#[test]
fn a_wall_moved_by_two_centimetres_is_refused_as_another_world() {
    let mut world = World::preset("default").unwrap();
    world.bases[1].position.x += 0.02; // the name stays `default`
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("default.toml");
    std::fs::write(&path, world_toml(&world)).unwrap();
    daemon_refuses(
        "moved_wall",
        &["--world", path.to_str().unwrap()],
        "runs another world than this daemon",
    );
}

#[test]
fn another_arm_is_refused_as_another_arm() {
    daemon_refuses(
        "other_arm",
        &["--arm", "seed"],
        "runs another arm than this daemon",
    );
}
