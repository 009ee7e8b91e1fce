//! What both simulators measure of their two ends: each end's magnet as the boundary's
//! [`EndState`].
use inchworm_backend::EndState;
use inchworm_kinematics::Electromagnet;

/// Both ends' measured state from their simulated magnets (which sense no coil current).
pub(crate) fn end_states(magnets: &[Electromagnet; 2]) -> [EndState; 2] {
    magnets.map(|magnet| EndState {
        magnet_on: magnet.is_on(),
        latched_base: magnet.latched_base(),
        latch_failed: magnet.latch_failed(),
        // A simulated magnet has no current sense.
        coil_current_ma: 0,
    })
}
