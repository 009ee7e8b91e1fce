//! The daemon's `Status` as the live page reads it: the drawn pose (from the
//! support end's base and roll, through the kinematics crate) and the goal.
use inchworm_kinematics::{ArmEnd, ArmModel, World};
use inchworm_protocol::{AbortCause, EmergencyStopState, OutcomeCode, PhaseCode, Status};
use inchworm_walk_page::{magnet_state, root_from_support, skeleton};
use serde_json::{json, Value};

/// One message for the page; `t_s` is the time since `armctl view` started.
pub fn message(s: &Status, model: &ArmModel, world: &World, t_s: f64) -> Option<Value> {
    let support = if s.support_end == 0 {
        ArmEnd::End0
    } else {
        ArmEnd::End1
    };
    let base = usize::try_from(s.latched_base[support.index()]).ok()?;
    let root = root_from_support(model, world, support, base, s.support_roll, &s.q)?;
    let magnets = [0, 1].map(|e| magnet_state(s.magnet_on[e] != 0, s.latched[e] != 0) as u8);
    Some(json!({
        "t": t_s,
        "tick": s.tick,
        "phase": PhaseCode::describe(s.phase),
        "support_end": s.support_end,
        "latched": [s.latched[0] != 0, s.latched[1] != 0],
        "latched_base": [s.latched_base_names[0].as_str(), s.latched_base_names[1].as_str()],
        "magnets": magnets,
        "q": s.q,
        "pose": skeleton(model, &root, &s.q),
        "goal_active": s.goal_active != 0,
        "active_goal_id": s.active_goal_id,
        "steps_done": s.steps_done,
        "steps_total": s.steps_total,
        "step_progress": s.step_progress,
        "target_base": s.target_base.as_str(),
        "last_goal_id": s.last_goal_id,
        "last_outcome": OutcomeCode::describe(s.last_outcome),
        "last_cause": AbortCause::describe(s.last_cause),
        "last_reason": s.last_reason.as_str(),
        "missed_deadlines": s.missed_deadlines,
        "estop": EmergencyStopState::describe(s.estop),
        "brakes_engaged": s.brakes_engaged != 0,
    }))
}
