//! The daemon's health as one `diagnostic_msgs/msg/DiagnosticStatus`: its
//! level and message from what the status says (a fault, an emergency stop, a
//! silent backend, records it cannot write, another arm or world than the
//! bridge's), or that no status comes at all; the status's figures as
//! key-values.
use crate::messages::{DiagnosticStatus, KeyValue, Level};
use inchworm_protocol::{
    AbortCause, DaemonFault, EmergencyStopState, OutcomeCode, PhaseCode, Status,
};

/// The name of the daemon's entry in `/diagnostics`.
pub const DAEMON_ENTRY: &str = "inchworm: daemon";

/// What the bridge knows of the daemon.
#[derive(Debug, Clone, Copy)]
pub enum Seen<'a> {
    /// No status has come since the bridge started.
    Never { waited_s: f64 },
    /// The newest status is `silent_s` old: the daemon is gone or stalled.
    Silent { last: &'a Status, silent_s: f64 },
    /// Statuses come but their tick has not advanced for `stalled_s`: the
    /// daemon's loop is stalled.
    Stalled { last: &'a Status, stalled_s: f64 },
    /// A fresh status.
    Live(&'a Status),
}

/// The daemon's entry; `setup_mismatch` says why the daemon's arm or world is
/// not the bridge's (its frames would then be wrong).
pub fn daemon_status(
    instance: &str,
    seen: Seen<'_>,
    setup_mismatch: Option<&str>,
) -> DiagnosticStatus {
    let (level, message, status) = match seen {
        Seen::Never { waited_s } => (
            Level::Error,
            format!(
                "no status from a daemon on instance `{instance}` in {waited_s:.1} s: start armd and its backend with --instance {instance}"
            ),
            None,
        ),
        Seen::Silent { last, silent_s } => (
            Level::Error,
            format!(
                "the daemon on instance `{instance}` is gone: no status for {silent_s:.1} s (its last said {})",
                PhaseCode::describe(last.phase)
            ),
            Some(last),
        ),
        Seen::Stalled { last, stalled_s } => (
            Level::Error,
            format!(
                "the daemon on instance `{instance}` publishes, but its loop has not ticked for {stalled_s:.1} s (tick {})",
                last.tick
            ),
            Some(last),
        ),
        Seen::Live(s) => {
            let (level, message) = live_verdict(s, setup_mismatch);
            (level, message, Some(s))
        }
    };
    DiagnosticStatus {
        level: level as u8,
        name: DAEMON_ENTRY.to_string(),
        message,
        hardware_id: instance.to_string(),
        values: status.map(figures).unwrap_or_default(),
    }
}

/// The worst thing a live status says, first found in this order.
fn live_verdict(s: &Status, setup_mismatch: Option<&str>) -> (Level, String) {
    if let Some(why) = setup_mismatch {
        return (Level::Error, why.to_string());
    }
    if s.fault() != Ok(DaemonFault::None) {
        return (
            Level::Error,
            format!(
                "fault {}: {} (the arm holds; reset clears it)",
                DaemonFault::describe(s.fault_code),
                s.fault_detail.as_str()
            ),
        );
    }
    if s.estop() != Ok(EmergencyStopState::Clear) {
        return (
            Level::Error,
            format!("emergency stop: {}", EmergencyStopState::describe(s.estop)),
        );
    }
    if s.backend_alive == 0 {
        return (
            Level::Error,
            format!(
                "the backend does not answer (newest feedback {} ms old)",
                s.feedback_age_ms
            ),
        );
    }
    if s.records_unwritten > 0 {
        return (
            Level::Warn,
            format!(
                "{} records not written: {}",
                s.records_unwritten,
                s.output_fault.as_str()
            ),
        );
    }
    let goal = if s.goal_active != 0 {
        format!(
            ", goal {} step {}/{} to {}",
            s.active_goal_id,
            s.steps_done + 1,
            s.steps_total,
            s.target_base.as_str()
        )
    } else {
        String::new()
    };
    (Level::Ok, format!("{}{goal}", PhaseCode::describe(s.phase)))
}

fn figures(s: &Status) -> Vec<KeyValue> {
    let kv = |key: &str, value: String| KeyValue {
        key: key.to_string(),
        value,
    };
    vec![
        kv("phase", PhaseCode::describe(s.phase).into_owned()),
        kv("tick", s.tick.to_string()),
        kv("missed deadlines", s.missed_deadlines.to_string()),
        kv("backend alive", (s.backend_alive != 0).to_string()),
        kv("feedback age (ms)", s.feedback_age_ms.to_string()),
        kv("fault", DaemonFault::describe(s.fault_code).into_owned()),
        kv("fault detail", s.fault_detail.as_str().to_string()),
        kv(
            "emergency stop",
            EmergencyStopState::describe(s.estop).into_owned(),
        ),
        kv("support end", s.support_end.to_string()),
        kv("end 0 base", s.latched_base_names[0].as_str().to_string()),
        kv("end 1 base", s.latched_base_names[1].as_str().to_string()),
        kv("goal active", (s.goal_active != 0).to_string()),
        kv("active goal", s.active_goal_id.to_string()),
        kv("last goal", s.last_goal_id.to_string()),
        kv(
            "last outcome",
            OutcomeCode::describe(s.last_outcome).into_owned(),
        ),
        kv(
            "last cause",
            AbortCause::describe(s.last_cause).into_owned(),
        ),
        kv("last reason", s.last_reason.as_str().to_string()),
        kv("records unwritten", s.records_unwritten.to_string()),
        kv(
            "daemon incarnation",
            format!("{:016x}", s.daemon_incarnation),
        ),
        kv(
            "backend incarnation",
            format!("{:016x}", s.backend_incarnation),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn live() -> Status {
        let mut s = Status::empty();
        s.backend_alive = 1;
        s
    }

    #[test]
    fn a_healthy_daemon_is_ok_and_names_its_phase() {
        let s = live();
        let d = daemon_status("i", Seen::Live(&s), None);
        assert_eq!(d.level, Level::Ok as u8);
        assert_eq!(d.message, "idle");
        assert!(d.values.iter().any(|kv| kv.key == "missed deadlines"));
    }

    #[test]
    fn a_fault_a_dead_backend_and_another_setup_are_errors_saying_which() {
        let mut s = live();
        s.fault_code = DaemonFault::LatchMismatch as u8;
        let d = daemon_status("i", Seen::Live(&s), None);
        assert_eq!(d.level, Level::Error as u8);
        assert!(
            d.message.contains(DaemonFault::LatchMismatch.name()),
            "{}",
            d.message
        );

        let mut s = live();
        s.backend_alive = 0;
        s.feedback_age_ms = 700;
        let d = daemon_status("i", Seen::Live(&s), None);
        assert_error_saying(&d, "700 ms");

        let d = daemon_status("i", Seen::Live(&live()), Some("another arm"));
        assert_eq!(
            (d.level, d.message.as_str()),
            (Level::Error as u8, "another arm")
        );
    }

    /// `d` is an error whose message says `words`.
    fn assert_error_saying(d: &DiagnosticStatus, words: &str) {
        assert_eq!(d.level, Level::Error as u8, "{}", d.message);
        assert!(d.message.contains(words), "{}", d.message);
    }

    #[test]
    fn a_silent_or_absent_daemon_is_an_error_naming_the_instance() {
        let s = live();
        let silent = Seen::Silent {
            last: &s,
            silent_s: 2.5,
        };
        let d = daemon_status("arm7", silent, None);
        assert_error_saying(&d, "`arm7` is gone: no status for 2.5 s");
        assert!(!d.values.is_empty());
        let stalled = Seen::Stalled {
            last: &s,
            stalled_s: 1.5,
        };
        let d = daemon_status("arm7", stalled, None);
        assert_error_saying(&d, "loop has not ticked for 1.5 s");
        let d = daemon_status("arm7", Seen::Never { waited_s: 1.0 }, None);
        assert_error_saying(&d, "--instance arm7");
        assert!(d.values.is_empty());
    }
}
