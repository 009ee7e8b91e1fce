//! The user's `reset` as a backend sees it: the daemon counts its reset
//! requests in every setpoint ([`Setpoint::reset_seq`]); a change from the
//! previous setpoint of the same daemon incarnation is one request. The first
//! setpoint of a daemon (a new incarnation, or the first this backend sees)
//! only sets the mark, so a restart never resets anything.
use inchworm_protocol::Setpoint;

/// Tells the setpoints that carry a new reset request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ResetRequests {
    /// The daemon incarnation and its reset count last seen.
    last: Option<(u64, u16)>,
}

impl ResetRequests {
    /// Whether `setpoint` asks for a reset; remembers its mark either way.
    pub fn requested(&mut self, setpoint: &Setpoint) -> bool {
        let mark = (setpoint.daemon_incarnation, setpoint.reset_seq);
        let new = matches!(self.last, Some((daemon, seq)) if daemon == mark.0 && seq != mark.1);
        self.last = Some(mark);
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setpoint(daemon: u64, reset_seq: u16) -> Setpoint {
        let mut s = Setpoint::new(1, 0, [0.0; 7], [0.0; 7], [0.0; 7], [true, false]);
        s.daemon_incarnation = daemon;
        s.reset_seq = reset_seq;
        s
    }

    #[test]
    fn a_change_of_the_count_is_one_request_and_repeats_are_none() {
        let mut r = ResetRequests::default();
        assert!(
            !r.requested(&setpoint(7, 0)),
            "the first setpoint sets the mark"
        );
        assert!(!r.requested(&setpoint(7, 0)));
        assert!(r.requested(&setpoint(7, 1)));
        assert!(
            !r.requested(&setpoint(7, 1)),
            "one request, not one per setpoint"
        );
        assert!(r.requested(&setpoint(7, 2)));
        assert!(
            r.requested(&setpoint(7, 1)),
            "any change counts, wrapping included"
        );
    }

    #[test]
    fn a_new_daemon_or_a_first_setpoint_with_a_count_resets_nothing() {
        let mut r = ResetRequests::default();
        assert!(
            !r.requested(&setpoint(7, 5)),
            "a backend restarted under a daemon"
        );
        assert!(!r.requested(&setpoint(8, 0)), "a daemon restarted");
        assert!(r.requested(&setpoint(8, 1)));
    }
}
