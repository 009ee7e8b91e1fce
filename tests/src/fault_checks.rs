//! Set-ups and checks the backend-fault tests share: a station on the default
//! arm and world in a folder of its own, and a step refused for the fault that
//! stands.
use crate::Station;

/// armsim and armd on the default world for `test`, armd writing into `out`
/// under a fresh temporary folder (kept as long as the returned folder lives).
pub fn default_station(test: &str) -> (tempfile::TempDir, Station) {
    let dir = tempfile::tempdir().unwrap();
    let station = Station::start(test, "default", "default", &dir.path().join("out"));
    (dir, station)
}

/// A step to `base` is refused with the cause `fault-active` and a reason that
/// names the fault standing: it starts `fault: <fault>`. Returns the answer.
pub fn assert_refused_for_fault(station: &Station, base: &str, fault: &str) -> serde_json::Value {
    let refused = station.refused_step(base);
    assert_eq!(refused["cause"], "fault-active", "{refused}");
    let reason = refused["reason"]
        .as_str()
        .unwrap_or_else(|| panic!("the refusal has no reason: {refused}"));
    assert!(
        reason.starts_with(&format!("fault: {fault}")),
        "the refusal names the fault `{fault}`: {refused}"
    );
    refused
}
