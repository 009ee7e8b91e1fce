//! The safety invariants of a walk, checked on every telemetry row: never
//! both ends free, consecutive ticks, no setpoint step beyond a joint's
//! velocity limit, an unlatch only while the other end is latched, and every
//! latch inside a base's capture envelope. One check for every demo test.
use crate::Telemetry;
use inchworm_kinematics::{ArmModel, World};

/// Latches and unlatches seen, once every row has passed the checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LatchCounts {
    pub latches: usize,
    pub unlatches: usize,
}

/// Panics, naming the row, at the first row that breaks an invariant.
pub fn assert_walk_invariants(
    t: &Telemetry,
    model: &ArmModel,
    world: &World,
    rate_hz: f64,
) -> LatchCounts {
    let dt = 1.0 / rate_hz;
    let mut counts = LatchCounts {
        latches: 0,
        unlatches: 0,
    };
    for i in 0..t.len() {
        let latched = [t.get(i, "latched0") > 0.5, t.get(i, "latched1") > 0.5];
        assert!(latched[0] || latched[1], "row {i}: both ends unlatched");
        if i == 0 {
            continue;
        }
        assert_eq!(
            t.get(i, "tick"),
            t.get(i - 1, "tick") + 1.0,
            "row {i}: ticks are consecutive"
        );
        for j in 0..7 {
            let col = format!("q_set_{}", j + 1);
            let step = (t.get(i, &col) - t.get(i - 1, &col)).abs();
            let limit = model.limits[j].max_velocity * dt;
            assert!(
                step <= limit * (1.0 + 1e-6) + 1e-12,
                "row {i}: joint {} stepped {step} rad > {limit}",
                j + 1
            );
        }
        for e in 0..2 {
            let o = 1 - e;
            let was = t.get(i - 1, &format!("latched{e}")) > 0.5;
            if was && !latched[e] {
                counts.unlatches += 1;
                assert!(
                    latched[o] && t.get(i - 1, &format!("latched{o}")) > 0.5,
                    "row {i}: end {e} unlatched while end {o} was not latched"
                );
            }
            if !was && latched[e] {
                counts.latches += 1;
                let p = nalgebra::Point3::new(
                    t.get(i, &format!("end{e}_x")),
                    t.get(i, &format!("end{e}_y")),
                    t.get(i, &format!("end{e}_z")),
                );
                let a = nalgebra::Vector3::new(
                    t.get(i, &format!("end{e}_ax")),
                    t.get(i, &format!("end{e}_ay")),
                    t.get(i, &format!("end{e}_az")),
                );
                let inside = world.bases.iter().any(|b| {
                    (b.position - p).norm() <= world.envelope.position_tolerance
                        && a.normalize().dot(&b.axis).clamp(-1.0, 1.0).acos()
                            <= world.envelope.angle_tolerance
                });
                assert!(
                    inside,
                    "row {i}: end {e} latched at {p:?} axis {a:?}, outside every capture envelope"
                );
            }
        }
    }
    counts
}
