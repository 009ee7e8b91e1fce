//! The backend conformance suite, run on the kinematic backend: an ideal
//! backend, so every tolerance is exact.
use inchworm_backend::conformance::Tolerances;
use inchworm_sim::KinematicBackend;

inchworm_backend::conformance_suite!(
    kinematic,
    KinematicBackend::new,
    Tolerances::IDEAL,
    simulator
);
