//! Status for people and for scripts.
use inchworm_protocol::{
    AbortCause, DaemonFault, DriveReport, DriveReportError, EmergencyStopSource,
    EmergencyStopState, HoldTestResult, LatchHealth, OutcomeCode, PhaseCode, Status,
};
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

/// Whether the daemon still waits for its backend's first feedback (then no
/// feedback age or liveness means anything yet).
fn waiting_for_backend(s: &Status) -> bool {
    s.phase == PhaseCode::WaitingForBackend as u8
}

/// The status text's backend line.
fn backend_line(s: &Status) -> String {
    if waiting_for_backend(s) {
        return "  backend: none yet (armd waits for the first feedback of armsim or armhw on this instance)\n".to_string();
    }
    format!(
        "  backend: {}, last feedback {} ms ago, incarnation {:016x}\n",
        if s.backend_alive != 0 {
            "alive"
        } else {
            "LOST"
        },
        s.feedback_age_ms,
        s.backend_incarnation
    )
}

pub fn to_json(s: &Status) -> Value {
    json!({
        "phase": PhaseCode::describe(s.phase),
        "support_end": s.support_end,
        "support_base": base_or_none(s, s.support_end as usize),
        "latched": [s.latched[0] != 0, s.latched[1] != 0],
        "latched_base": [base_or_none(s, 0), base_or_none(s, 1)],
        "magnet_on": [s.magnet_on[0] != 0, s.magnet_on[1] != 0],
        "q_commanded": s.q,
        "q_measured": s.q_measured,
        "backend": {
            "alive": s.backend_alive != 0,
            "connected": !waiting_for_backend(s),
            "feedback_age_ms": (!waiting_for_backend(s)).then_some(s.feedback_age_ms),
            "incarnation": format!("{:016x}", s.backend_incarnation),
        },
        "fault": fault_json(s),
        "estop": estop_json(s),
        "jog": {
            "active": s.jog_active != 0,
            "stopped": (!s.jog_stop.is_empty()).then(|| s.jog_stop.as_str()),
            "commands": s.jog_commands,
        },
        "stance_adopted": (s.stance_record_unix_s != 0)
            .then(|| inchworm_daemon::records::stance_record::adopted_from(s.stance_record_unix_s)),
        "drives": drives_json(s),
        "latch_health": s.latch_health.iter().map(latch_health_json).collect::<Vec<_>>(),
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
            "outcome": OutcomeCode::describe(s.last_outcome),
            "cause": AbortCause::describe(s.last_cause),
            "reason": s.last_reason.as_str(),
        },
        "tick": s.tick,
        "missed_deadlines": s.missed_deadlines,
        "records_unwritten": s.records_unwritten,
        "output_fault": (!s.output_fault.is_empty()).then(|| s.output_fault.as_str()),
    })
}

/// One end's newest latch: `null` before its first.
fn latch_health_json(h: &LatchHealth) -> Value {
    if h.latches == 0 {
        return Value::Null;
    }
    json!({
        "base": h.base_name.as_str(),
        "latches": h.latches,
        "time_to_latch_s": h.time_to_latch_s,
        "coil_current_ma": h.coil_current_ma,
        "hold_test": {
            "coil_min_ma": h.hold_coil_min_ma,
            "result": HoldTestResult::describe(h.hold_result),
            "pull_m": h.hold_pull_m,
            "force_n": h.hold_force_n,
            "torque_nm": h.hold_torque_nm,
        },
    })
}

/// The status text's line on end `end`'s newest latch, if it made one.
fn latch_health_text(end: usize, h: &LatchHealth) -> Option<String> {
    (h.latches > 0).then(|| {
        let test = match h.hold_result() {
            Ok(HoldTestResult::None) => "no hold test".to_string(),
            Ok(result) => format!(
                "hold test {} (pull {:.1} mm, {:.0} N, {:.1} N m)",
                result.name(),
                h.hold_pull_m * 1e3,
                h.hold_force_n,
                h.hold_torque_nm
            ),
            Err(e) => format!("hold test unreadable ({e})"),
        };
        let coil = if h.coil_current_ma > 0.0 {
            format!(
                ", coil {:.0} mA (lowest in test {:.0} mA)",
                h.coil_current_ma, h.hold_coil_min_ma
            )
        } else {
            String::new()
        };
        format!(
            "  end {end} latch: {} in {:.2} s{coil}, {test}; {} latch{} since start\n",
            h.base_name,
            h.time_to_latch_s,
            h.latches,
            if h.latches == 1 { "" } else { "es" }
        )
    })
}

/// The emergency stop: `null` when clear, else its state and source; the brakes and
/// the backend's input always.
fn estop_json(s: &Status) -> Value {
    json!({
        "state": EmergencyStopState::describe(s.estop),
        "source": (s.estop != EmergencyStopState::Clear as u8)
            .then(|| EmergencyStopSource::describe(s.estop_source)),
        "brakes_engaged": s.brakes_engaged != 0,
        "input_pressed": s.estop_input != 0,
    })
}

/// The status text's emergency-stop line, when there is anything to say.
fn estop_text(s: &Status) -> Option<String> {
    let state = s.estop();
    let next = match state {
        Ok(EmergencyStopState::Clear) => None,
        Ok(EmergencyStopState::Stopping) => Some("decelerating; the brakes engage at rest"),
        Ok(EmergencyStopState::Braked) => Some("`armctl estop --release`, then `armctl reset`"),
        Ok(EmergencyStopState::Released) => Some("`armctl reset` releases the brakes"),
        Err(_) => Some("unknown state"),
    };
    let brakes = if s.brakes_engaged != 0 {
        "brakes engaged"
    } else {
        "brakes off"
    };
    let input = if s.estop_input != 0 {
        ", the backend's emergency-stop input is PRESSED"
    } else {
        ""
    };
    match next {
        None if s.brakes_engaged == 0 && s.estop_input == 0 => None,
        None => Some(format!("  {brakes}{input}\n")),
        Some(next) => Some(format!(
            "  EMERGENCY STOP {} (from {}); {brakes}{input}; {next}\n",
            EmergencyStopState::describe(s.estop),
            EmergencyStopSource::describe(s.estop_source)
        )),
    }
}

fn fault_json(s: &Status) -> Value {
    match s.fault() {
        Ok(DaemonFault::None) => Value::Null,
        Ok(kind) => json!({"kind": kind.name(), "detail": s.fault_detail.as_str()}),
        Err(unknown) => json!({"kind": unknown.to_string(), "detail": s.fault_detail.as_str()}),
    }
}

/// `null` when the backend has no drives (a simulator); else one object per joint.
fn drives_json(s: &Status) -> Value {
    match s.drives.reports() {
        Ok(None) => Value::Null,
        Ok(Some(drives)) => drives
            .iter()
            .enumerate()
            .map(|(j, d)| {
                json!({
                    "joint": j + 1,
                    "state": state_name(d),
                    "error_code": format!("0x{:04X}", d.error_code),
                    "following_error_rad": d.following_error_rad,
                })
            })
            .collect(),
        Err(e) => json!({"error": e.to_string()}),
    }
}

fn state_name(d: &DriveReport) -> &'static str {
    d.state().map_or("unknown", |state| state.name())
}

/// One line: the state most drives are in, every other drive by joint, error codes
/// that are set, and the largest following error.
fn drives_text(drives: Result<Option<&[DriveReport; 7]>, DriveReportError>) -> String {
    let drives = match drives {
        Ok(None) => return "drives: none reported (this backend has no drives)".to_string(),
        Ok(Some(d)) => d,
        Err(e) => return format!("drives: unreadable ({e})"),
    };
    let most = drives
        .iter()
        .map(state_name)
        .max_by_key(|name| drives.iter().filter(|d| state_name(d) == *name).count())
        .unwrap_or("unknown");
    let mut parts = vec![];
    for (j, d) in drives.iter().enumerate() {
        let name = state_name(d);
        match (name == most, d.error_code) {
            (true, 0) => {}
            (true, code) => parts.push(format!("joint {} error 0x{code:04X}", j + 1)),
            (false, 0) => parts.push(format!("joint {} {name}", j + 1)),
            (false, code) => parts.push(format!("joint {} {name} (error 0x{code:04X})", j + 1)),
        }
    }
    let same = drives.iter().filter(|d| state_name(d) == most).count();
    let (worst, lag) = drives
        .iter()
        .enumerate()
        .map(|(j, d)| (j, d.following_error_rad.abs()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, 0.0));
    let mut line = format!("drives: {same} {most}");
    for p in parts {
        line += ", ";
        line += &p;
    }
    line + &format!(
        "; largest following error {lag:.6} rad (joint {})",
        worst + 1
    )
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
        PhaseCode::describe(s.phase),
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
    if s.last_outcome() != Ok(OutcomeCode::None) {
        out += &format!(
            "  last goal {}: {}",
            s.last_goal_id,
            OutcomeCode::describe(s.last_outcome)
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
    if let Some(line) = estop_text(s) {
        out += &line;
    }
    if s.jog_active != 0 {
        out += "  jogging\n";
    }
    if !s.jog_stop.is_empty() {
        out += &format!("  last jog stopped: {}\n", s.jog_stop);
    }
    out += &backend_line(s);
    if s.stance_record_unix_s != 0 {
        out += &format!(
            "  {}\n",
            inchworm_daemon::records::stance_record::adopted_from(s.stance_record_unix_s)
        );
    }
    out += &format!("  {}\n", drives_text(s.drives.reports()));
    for (end, h) in s.latch_health.iter().enumerate() {
        if let Some(line) = latch_health_text(end, h) {
            out += &line;
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_protocol::{DriveReports, DriveState};

    #[test]
    fn latch_health_shows_the_newest_latch_of_each_end_that_made_one() {
        let mut s = Status::empty();
        s.latch_health[1] = LatchHealth {
            time_to_latch_s: 0.031,
            hold_pull_m: 0.0019,
            hold_force_n: 150.3,
            hold_torque_nm: 10.16,
            latches: 2,
            base: 1,
            base_name: inchworm_protocol::Name::new("wall"),
            hold_result: HoldTestResult::Passed as u8,
            ..LatchHealth::none()
        };
        let text = to_text("i", &s);
        assert!(
            text.contains("end 1 latch: wall in 0.03 s, hold test passed (pull 1.9 mm, 150 N, 10.2 N m); 2 latches since start"),
            "{text}"
        );
        assert!(!text.contains("end 0 latch"), "{text}");
        let json = to_json(&s);
        assert_eq!(json["latch_health"][0], Value::Null);
        assert_eq!(json["latch_health"][1]["hold_test"]["result"], "passed");
        assert_eq!(json["latch_health"][1]["base"], "wall");
    }

    fn with_drives(drives: DriveReports) -> Status {
        Status {
            drives,
            ..Status::empty()
        }
    }

    #[test]
    fn an_emergency_stop_is_said_with_what_comes_next() {
        let mut s = Status::empty();
        assert!(!to_text("i", &s).contains("EMERGENCY"));
        assert_eq!(to_json(&s)["estop"]["state"], "clear");
        assert_eq!(to_json(&s)["estop"]["source"], Value::Null);
        s.estop = EmergencyStopState::Braked as u8;
        s.estop_source = EmergencyStopSource::BackendInput as u8;
        s.brakes_engaged = 1;
        let text = to_text("i", &s);
        assert!(
            text.contains("EMERGENCY STOP braked (from the backend's emergency-stop input); brakes engaged; `armctl estop --release`, then `armctl reset`"),
            "{text}"
        );
        let j = to_json(&s);
        assert_eq!(j["estop"]["state"], "braked");
        assert_eq!(j["estop"]["brakes_engaged"], true);
    }

    #[test]
    fn a_backend_without_drives_says_so_in_text_and_json() {
        let s = with_drives(DriveReports::none());
        assert!(to_text("x", &s).contains("drives: none reported (this backend has no drives)"));
        assert_eq!(to_json(&s)["drives"], Value::Null);
    }

    #[test]
    fn a_faulted_drive_is_named_with_its_code_and_the_others_summed_up() {
        let mut d = [DriveReport::new(DriveState::QuickStopActive, 0, 1e-6); 7];
        d[2] = DriveReport::new(DriveState::Fault, 0xFF01, -0.002);
        let s = with_drives(DriveReports::of(d));
        let text = to_text("x", &s);
        assert!(
            text.contains(
                "drives: 6 quick stop active, joint 3 fault (error 0xFF01); largest following error 0.002000 rad (joint 3)"
            ),
            "{text}"
        );
        let json = to_json(&s);
        assert_eq!(json["drives"][2]["state"], "fault");
        assert_eq!(json["drives"][2]["error_code"], "0xFF01");
        assert_eq!(json["drives"][2]["joint"], 3);
        assert_eq!(json["drives"][0]["state"], "quick stop active");
    }

    #[test]
    fn unreadable_drive_reports_are_said_to_be_unreadable() {
        let mut r = DriveReports::of([DriveReport::new(DriveState::OperationEnabled, 0, 0.0); 7]);
        r.drives[1].state = 42;
        let s = with_drives(r);
        assert!(to_text("x", &s)
            .contains("drives: unreadable (drive of joint 2: drive state code 42 is unknown)"));
        assert!(to_json(&s)["drives"]["error"]
            .as_str()
            .unwrap()
            .contains("42"));
    }
}
