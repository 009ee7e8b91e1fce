//! `armctl plan`, `route` and `walk --to` against a running armd and armsim:
//! the dry run names its phases and nothing moves; a setup other than the
//! daemon's is refused; the route is walked and ends where it said.
use inchworm_tests::{text, Station};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(120);

#[test]
fn plan_and_route_dry_run_and_walk_to_walks_the_route() {
    let dir = tempfile::tempdir().unwrap();
    let station = Station::start("plan_route", "default", "default", &dir.path().join("out"));
    let before = station.status();

    let out = station.armctl(&["plan", "wall", "--json"], LIMIT);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(plan["accepted"], true);
    let phases: Vec<&str> = plan["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["phase"].as_str().unwrap())
        .collect();
    assert_eq!(
        phases,
        ["transfer", "approach", "latch"],
        "end 1 starts free"
    );
    assert!(plan["motion_s"].as_f64().unwrap() > 0.0);
    assert!(plan["nearest"]["distance_m"].as_f64().unwrap() >= plan["margin_m"].as_f64().unwrap());
    assert_eq!(
        station.status()["q_commanded"],
        before["q_commanded"],
        "a plan moves nothing"
    );

    let other = station.armctl(&["plan", "wall", "--arm", "seed"], LIMIT);
    assert!(!other.status.success());
    assert!(
        text(&other.stderr).contains("runs another arm than --arm seed"),
        "{}",
        text(&other.stderr)
    );
    let refused = station.armctl(&["plan", "floor"], LIMIT);
    assert_eq!(refused.status.code(), Some(1));
    assert!(text(&refused.stdout).contains("cannot be done: base `floor` is occupied"));

    let out = station.armctl(&["route", "ceiling", "--json"], LIMIT);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let route: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(route["shortest"], "steps");
    let steps: Vec<&str> = route["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["base"].as_str().unwrap())
        .collect();
    assert_eq!(steps.last(), Some(&"ceiling"));

    let walk = station.armctl(&["walk", "--to", "ceiling"], LIMIT);
    assert!(walk.status.success(), "{}", text(&walk.stderr));
    assert!(
        text(&walk.stdout).contains("succeeded"),
        "{}",
        text(&walk.stdout)
    );
    let after = station.status();
    assert_eq!(after["support_base"], "ceiling", "{after}");
}
