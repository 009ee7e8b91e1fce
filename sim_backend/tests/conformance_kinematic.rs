//! The backend conformance suite, run on the kinematic backend.
use inchworm_sim::conformance;
use inchworm_sim::KinematicBackend;

#[test]
fn kinematic_backend_enforces_the_lifecycle() {
    conformance::enforces_the_lifecycle(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_starts_latched_where_the_world_says() {
    conformance::starts_latched_where_the_world_says(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_follows_setpoints_within_velocity_limits() {
    conformance::follows_setpoints_within_velocity_limits(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_reports_magnets_truthfully() {
    conformance::reports_magnets_truthfully(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_refuses_a_latch_outside_the_capture_envelope() {
    conformance::refuses_a_latch_outside_the_capture_envelope(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_latches_inside_the_capture_envelope_after_settling() {
    conformance::latches_inside_the_capture_envelope_after_settling(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_holds_on_lost_commands() {
    conformance::holds_on_lost_commands(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_rejects_bad_setpoints_without_moving() {
    conformance::rejects_bad_setpoints_without_moving(&KinematicBackend::new);
}

#[test]
fn kinematic_backend_passes_the_whole_suite_in_one_run() {
    conformance::run_all(KinematicBackend::new);
}
