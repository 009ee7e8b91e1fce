//! The backend conformance suite, run on the physics backend: a tracking
//! backend, so it is held to a stated error and settle time.
use inchworm_backend::conformance::Tolerances;
use inchworm_sim::PhysicsBackend;

/// Force-based motors (400 N m/rad, 40 N m s/rad) lag a reference at 80% of
/// the velocity and acceleration limits by a few milliradians.
const PHYSICS: Tolerances = Tolerances {
    tracking_rad: 0.02,
    final_rad: 1e-3,
    settle_ns: 500_000_000,
    velocity_slack: 0.1,
    still_rad: 1e-4,
    still_rad_per_s: 1e-3,
};

inchworm_backend::conformance_suite!(physics, PhysicsBackend::new, PHYSICS, simulator);
