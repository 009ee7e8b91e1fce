//! Status for people and for scripts.
use inchworm_protocol::{DaemonFault, OutcomeCode, Status};
use serde_json::{json, Value};

fn base_or_none(s: &Status, end: usize) -> Option<String> {
    (s.latched[end] != 0).then(|| {
        let name = s.latched_base_names[end].as_str();
        if name.is_empty() {
            format!("base #{}", s.latched_base[end])
        } else {
            name.to_string()
        }
    })
}

pub fn to_json(s: &Status) -> Value {
    json!({
        "phase": s.phase().name(),
        "support_end": s.support_end,
        "support_base": base_or_none(s, s.support_end as usize),
        "latched": [s.latched[0] != 0, s.latched[1] != 0],
        "latched_base": [base_or_none(s, 0), base_or_none(s, 1)],
        "magnet_on": [s.magnet_on[0] != 0, s.magnet_on[1] != 0],
        "q_commanded": s.q,
        "q_measured": s.q_measured,
        "backend": {
            "alive": s.backend_alive != 0,
            "feedback_age_ms": s.feedback_age_ms,
            "incarnation": format!("{:016x}", s.backend_incarnation),
        },
        "fault": fault_json(s),
        "daemon_incarnation": format!("{:016x}", s.daemon_incarnation),
        "goal": {
            "active": s.goal_active != 0,
            "id": s.active_goal_id,
            "steps_done": s.steps_done,
            "steps_total": s.steps_total,
            "step_progress": s.step_progress,
            "target_base": s.target_base.as_str(),
        },
        "last_goal": {
            "id": s.last_goal_id,
            "outcome": s.last_outcome().name(),
            "reason": s.last_reason.as_str(),
        },
        "tick": s.tick,
        "missed_deadlines": s.missed_deadlines,
        "records_unwritten": s.records_unwritten,
        "output_fault": (!s.output_fault.is_empty()).then(|| s.output_fault.as_str()),
    })
}

fn fault_json(s: &Status) -> Value {
    match s.fault() {
        Ok(DaemonFault::None) => Value::Null,
        Ok(kind) => json!({"kind": kind.name(), "detail": s.fault_detail.as_str()}),
        Err(unknown) => json!({"kind": unknown.to_string(), "detail": s.fault_detail.as_str()}),
    }
}

fn joints(q: &[f64]) -> String {
    q.iter()
        .map(|v| format!("{v:.4}"))
        .collect::<Vec<_>>()
        .join(" ")
}

pub fn to_text(instance: &str, s: &Status) -> String {
    let end = |e: usize| {
        let magnet = if s.magnet_on[e] != 0 { "on" } else { "off" };
        let at = base_or_none(s, e).unwrap_or_else(|| "free".to_string());
        format!("{at}, magnet {magnet}")
    };
    let mut out = format!(
        "instance {instance}: phase {}, support end {} ({})\n  end 0: {}\n  end 1: {}\n",
        s.phase().name(),
        s.support_end,
        end(s.support_end as usize),
        end(0),
        end(1)
    );
    if s.goal_active != 0 {
        out += &format!(
            "  goal {}: step {} of {} to {} ({:.0} %)\n",
            s.active_goal_id,
            s.steps_done as u32 + 1,
            s.steps_total,
            s.target_base,
            s.step_progress * 100.0
        );
    } else {
        out += "  goal: none\n";
    }
    if s.last_outcome() != OutcomeCode::None {
        out += &format!(
            "  last goal {}: {}",
            s.last_goal_id,
            s.last_outcome().name()
        );
        if !s.last_reason.is_empty() {
            out += &format!(" ({})", s.last_reason);
        }
        out += "\n";
    }
    match s.fault() {
        Ok(DaemonFault::None) => {}
        Ok(kind) => out += &format!("  FAULT {}: {}\n", kind.name(), s.fault_detail),
        Err(unknown) => out += &format!("  FAULT {unknown}: {}\n", s.fault_detail),
    }
    out += &format!(
        "  backend: {}, last feedback {} ms ago, incarnation {:016x}\n",
        if s.backend_alive != 0 {
            "alive"
        } else {
            "LOST"
        },
        s.feedback_age_ms,
        s.backend_incarnation
    );
    out += &format!(
        "  q commanded [rad]: {}\n  q measured  [rad]: {}\n  ticks {}, missed deadlines {}",
        joints(&s.q),
        joints(&s.q_measured),
        s.tick,
        s.missed_deadlines
    );
    if !s.output_fault.is_empty() {
        out += &format!(
            "\n  records: {} not written ({})",
            s.records_unwritten, s.output_fault
        );
    }
    out
}
