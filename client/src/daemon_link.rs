//! A client's connection to a running daemon: commands, status, outcomes.
//!
//! One command layer ([`DaemonLink`]) over two links ([`Transport`]): the daemon's
//! iceoryx2 services on this host ([`LocalLink`]), or armgw over zenoh from another
//! host (`ground_link::RemoteLink`, `armctl --connect`).
use inchworm_protocol::{
    goal_id, AbortCause, CallError, Command, CommandClient, CommandResponse, Node, OutcomeCode,
    Status, TopicSubscriber,
};
use std::time::{Duration, Instant};
use thiserror::Error;

/// What the command layer needs of a link to the daemon.
pub trait Transport {
    /// The instance, for messages.
    fn instance(&self) -> &str;
    /// Whether a daemon serves commands at the other end.
    fn daemon_present(&mut self) -> Result<bool, LinkError>;
    fn call(&self, cmd: &Command, timeout: Duration) -> Result<CommandResponse, LinkError>;
    /// A status the daemon published since the last call, if any (unchecked: the
    /// command layer validates every status, whatever the link).
    fn newest(&mut self) -> Result<Option<Status>, LinkError>;
    /// How long nothing at all came over the link (a status or armgw's heartbeat);
    /// `None` for a link with nothing between this client and the daemon.
    fn link_silence(&self) -> Option<Duration> {
        None
    }
    /// Age of the newest status now, where the link can tell it.
    fn status_age(&self) -> Option<Duration> {
        None
    }
    /// The far end's locator, for a link to another host.
    fn locator(&self) -> Option<&str> {
        None
    }
}

#[derive(Debug, Error)]
pub enum LinkError {
    #[error("cannot open iceoryx2 ports for instance `{instance}`: {source}")]
    Open {
        instance: String,
        #[source]
        source: inchworm_protocol::OpenError,
    },
    #[error("cannot reach the daemon on instance `{instance}`: its files in {path} belong to {owner}, another user; run armctl as {owner} (iceoryx2 makes them readable by their owner only)")]
    ForeignFiles {
        instance: String,
        path: String,
        owner: String,
    },
    #[error("no daemon answers on instance `{instance}`: start armd (and armsim) with --instance {instance}, or run `armctl demo`")]
    NoDaemon { instance: String },
    #[error("the daemon on instance `{instance}` did not answer within {timeout_s:.1} s")]
    Timeout { instance: String, timeout_s: f64 },
    #[error("command to instance `{instance}` failed: {source}")]
    Call {
        instance: String,
        #[source]
        source: CallError,
    },
    #[error("the daemon on instance `{instance}` is gone ({silent_s:.1} s without status); goal {goal_id} lost")]
    DaemonGone {
        instance: String,
        goal_id: u64,
        silent_s: f64,
    },
    #[error("daemon restarted on instance `{instance}`; goal {goal_id} lost")]
    DaemonRestarted { instance: String, goal_id: u64 },
    #[error(transparent)]
    Request(#[from] inchworm_protocol::GoalRequestError),
    #[error(transparent)]
    Ground(#[from] inchworm_gateway::GroundError),
    #[error("link lost; goal {goal_id} still running on the arm (no word from armgw at {locator} for {silent_s:.1} s); `armctl --connect {locator} status` shows its outcome once the link is back")]
    LinkLost {
        locator: String,
        goal_id: u64,
        silent_s: f64,
    },
    #[error("goal {goal_id} ended while armctl could not see it: the daemon has run goal {newer} since; `armctl status` shows the newest goal only")]
    Superseded { goal_id: u64, newer: u64 },
    #[error("no status from the daemon on instance `{instance}` within {timeout_s:.1} s")]
    NoStatus { instance: String, timeout_s: f64 },
    #[error(
        "the daemon on instance `{instance}` published a status this armctl cannot read: {source}"
    )]
    BadStatus {
        instance: String,
        source: inchworm_protocol::ReportError,
    },
}

/// How a goal ended, as the client saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalResult {
    pub goal_id: u64,
    pub outcome: OutcomeCode,
    /// Why it did not succeed ([`AbortCause::None`] when it did).
    pub cause: AbortCause,
    /// The cause's text, for people.
    pub reason: String,
    pub duration_s: f64,
    pub final_status: Status,
}

/// The daemon's iceoryx2 services on this host.
pub struct LocalLink {
    instance: String,
    client: CommandClient,
    status: TopicSubscriber<Status>,
    // The node must outlive its ports.
    _node: Node,
}

impl LocalLink {
    pub fn open(instance: &str) -> Result<LocalLink, LinkError> {
        let open_err = |source| LinkError::Open {
            instance: instance.to_string(),
            source,
        };
        let node = Node::open_named(instance, "armctl").map_err(|e| {
            match inchworm_protocol::iceoryx2_files_of_another_user() {
                Some((path, owner)) => LinkError::ForeignFiles {
                    instance: instance.to_string(),
                    path: path.display().to_string(),
                    owner,
                },
                None => open_err(e),
            }
        })?;
        let client = CommandClient::open(&node).map_err(open_err)?;
        let status = TopicSubscriber::<Status>::open(&node).map_err(open_err)?;
        Ok(LocalLink {
            instance: instance.to_string(),
            client,
            status,
            _node: node,
        })
    }
}

impl Transport for LocalLink {
    fn instance(&self) -> &str {
        &self.instance
    }

    fn daemon_present(&mut self) -> Result<bool, LinkError> {
        Ok(self.client.daemon_present())
    }

    fn call(&self, cmd: &Command, timeout: Duration) -> Result<CommandResponse, LinkError> {
        self.client.call(cmd, timeout).map_err(|e| match e {
            CallError::NoDaemon { .. } => LinkError::NoDaemon {
                instance: self.instance.clone(),
            },
            CallError::Timeout { .. } => LinkError::Timeout {
                instance: self.instance.clone(),
                timeout_s: timeout.as_secs_f64(),
            },
            source => LinkError::Call {
                instance: self.instance.clone(),
                source,
            },
        })
    }

    fn newest(&mut self) -> Result<Option<Status>, LinkError> {
        Ok(self.status.latest().ok().flatten())
    }
}

/// The commands and waits every command of armctl shares, over either link.
pub struct DaemonLink {
    link: Box<dyn Transport>,
    newest: Option<Status>,
}

impl DaemonLink {
    /// The daemon of `instance` on this host.
    pub fn open(instance: &str) -> Result<DaemonLink, LinkError> {
        Ok(DaemonLink::over(Box::new(LocalLink::open(instance)?)))
    }

    /// The daemon of `instance`, here or (with `remote`) through armgw.
    pub fn connect(
        instance: &str,
        remote: Option<&crate::ground_link::RemoteTarget>,
    ) -> Result<DaemonLink, LinkError> {
        match remote {
            None => DaemonLink::open(instance),
            Some(target) => Ok(DaemonLink::over(Box::new(
                crate::ground_link::RemoteLink::connect(instance, target)?,
            ))),
        }
    }

    pub fn over(link: Box<dyn Transport>) -> DaemonLink {
        DaemonLink { link, newest: None }
    }

    /// Whether a daemon serves commands on this instance.
    pub fn daemon_present(&mut self) -> Result<bool, LinkError> {
        self.link.daemon_present()
    }

    pub fn instance(&self) -> &str {
        self.link.instance()
    }

    pub fn call(&self, cmd: &Command, timeout: Duration) -> Result<CommandResponse, LinkError> {
        self.link.call(cmd, timeout)
    }

    /// Age of the newest status, where the link can tell it (over armgw).
    pub fn status_age(&self) -> Option<Duration> {
        self.link.status_age()
    }

    /// The far end's locator when the daemon is on another host.
    pub fn locator(&self) -> Option<&str> {
        self.link.locator()
    }

    /// The newest status received since the last call, checked
    /// ([`Status::validate`]) before anything reads it.
    fn receive(&mut self) -> Result<Option<Status>, LinkError> {
        let Some(s) = self.link.newest()? else {
            return Ok(None);
        };
        s.validate().map_err(|source| LinkError::BadStatus {
            instance: self.link.instance().to_string(),
            source,
        })?;
        self.newest = Some(s);
        Ok(Some(s))
    }

    /// Newest status, waiting up to `timeout` for the first one.
    pub fn status(&mut self, timeout: Duration) -> Result<Status, LinkError> {
        let start = Instant::now();
        loop {
            self.receive()?;
            if let Some(s) = self.newest {
                if start.elapsed() >= Duration::from_millis(1) || timeout.is_zero() {
                    return Ok(s);
                }
            }
            if start.elapsed() >= timeout {
                return match self.newest {
                    Some(s) => Ok(s),
                    None => Err(LinkError::NoStatus {
                        instance: self.link.instance().to_string(),
                        timeout_s: timeout.as_secs_f64(),
                    }),
                };
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Follows the daemon's status until goal `goal_id` ends; `on_status` sees every new status.
    ///
    /// Over armgw a silent link is not a lost goal: the daemon owns it. armctl says so
    /// once (`link lost; goal N still running on the arm`) and goes on waiting for the
    /// link, and the outcome, until `timeout`.
    pub fn wait_for_goal(
        &mut self,
        goal_id: u64,
        timeout: Duration,
        mut on_status: impl FnMut(&Status),
    ) -> Result<GoalResult, LinkError> {
        let start = Instant::now();
        let mut last_tick = None;
        let mut last_news = Instant::now();
        let mut lost: Option<f64> = None;
        loop {
            if let Some(s) = self.receive()? {
                if !goal_id::issued_by(goal_id, s.daemon_incarnation) {
                    return Err(LinkError::DaemonRestarted {
                        instance: self.instance().to_string(),
                        goal_id,
                    });
                }
                // Any status is news that the daemon lives (its loop may be stalled).
                last_news = Instant::now();
                if last_tick != Some(s.tick) {
                    last_tick = Some(s.tick);
                    on_status(&s);
                }
                // A received status passed validate: its outcome and cause bytes are known codes.
                let outcome = s.last_outcome().unwrap_or(OutcomeCode::None);
                let cause = s.last_cause().unwrap_or(AbortCause::None);
                if s.last_goal_id == goal_id && outcome != OutcomeCode::None && s.goal_active == 0 {
                    return Ok(GoalResult {
                        goal_id,
                        outcome,
                        cause,
                        reason: s.last_reason.as_str().to_string(),
                        duration_s: start.elapsed().as_secs_f64(),
                        final_status: s,
                    });
                }
                // The daemon numbers its goals in order: a newer one finished or running
                // means this one ended unseen (while the link was down).
                let newest = s.last_goal_id.max(s.active_goal_id);
                if newest > goal_id && s.active_goal_id != goal_id {
                    return Err(LinkError::Superseded {
                        goal_id,
                        newer: newest,
                    });
                }
            }
            match self.link.link_silence() {
                Some(silent) if silent >= STATUS_SILENCE => {
                    if lost.is_none() {
                        eprintln!("armctl: link lost; goal {goal_id} still running on the arm");
                        lost = Some(silent.as_secs_f64());
                    }
                    // Nothing is known of the daemon while the link is down.
                    last_news = Instant::now();
                }
                _ => {
                    if lost.take().is_some() {
                        eprintln!("armctl: link back; following goal {goal_id}");
                    }
                }
            }
            if start.elapsed() >= timeout {
                if let (Some(silent), Some(locator), true) = (
                    self.link.link_silence(),
                    self.link.locator(),
                    lost.is_some(),
                ) {
                    return Err(LinkError::LinkLost {
                        locator: locator.to_string(),
                        goal_id,
                        silent_s: silent.as_secs_f64(),
                    });
                }
                return Err(LinkError::Timeout {
                    instance: self.instance().to_string(),
                    timeout_s: timeout.as_secs_f64(),
                });
            }
            if last_news.elapsed() >= STATUS_SILENCE {
                return Err(LinkError::DaemonGone {
                    instance: self.instance().to_string(),
                    goal_id,
                    silent_s: STATUS_SILENCE.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// The daemon publishes status every 10 ms; this much silence means it is gone.
const STATUS_SILENCE: Duration = Duration::from_secs(2);

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_protocol::{goal_id, Status};

    const INCARNATION: u64 = 0x0123_4567_89ab_cdef;

    /// A link that hands out scripted statuses at given times; `remote` says whether it
    /// reports link silence (as the link through armgw does) or not (as iceoryx2).
    struct Scripted {
        start: Instant,
        script: Vec<(Duration, Status)>,
        next: usize,
        last_word: Instant,
        remote: bool,
    }

    impl Scripted {
        fn new(remote: bool, script: Vec<(Duration, Status)>) -> Scripted {
            Scripted {
                start: Instant::now(),
                script,
                next: 0,
                last_word: Instant::now(),
                remote,
            }
        }
    }

    impl Transport for Scripted {
        fn instance(&self) -> &str {
            "scripted"
        }
        fn daemon_present(&mut self) -> Result<bool, LinkError> {
            Ok(true)
        }
        fn call(&self, _: &Command, _: Duration) -> Result<CommandResponse, LinkError> {
            Ok(CommandResponse::accepted(1))
        }
        fn newest(&mut self) -> Result<Option<Status>, LinkError> {
            let mut out = None;
            while self.next < self.script.len() && self.start.elapsed() >= self.script[self.next].0
            {
                out = Some(self.script[self.next].1);
                self.last_word = Instant::now();
                self.next += 1;
            }
            Ok(out)
        }
        fn link_silence(&self) -> Option<Duration> {
            self.remote.then(|| self.last_word.elapsed())
        }
        fn locator(&self) -> Option<&str> {
            self.remote.then_some("tls/arm:7447")
        }
    }

    fn running(goal: u64, tick: u64) -> Status {
        Status {
            daemon_incarnation: INCARNATION,
            goal_active: 1,
            active_goal_id: goal,
            steps_total: 1,
            tick,
            ..Status::empty()
        }
    }

    fn ended(goal: u64, tick: u64) -> Status {
        Status {
            daemon_incarnation: INCARNATION,
            last_goal_id: goal,
            last_outcome: OutcomeCode::Succeeded as u8,
            tick,
            ..Status::empty()
        }
    }

    #[test]
    fn over_a_remote_link_silence_is_not_a_lost_goal_and_the_outcome_comes_after() {
        let goal = goal_id::goal_id(INCARNATION, 3);
        // Nothing at all for 2.6 s (more than the silence bound), then the outcome.
        let script = vec![
            (Duration::ZERO, running(goal, 1)),
            (Duration::from_millis(2600), ended(goal, 2600)),
        ];
        let mut link = DaemonLink::over(Box::new(Scripted::new(true, script)));
        let r = link
            .wait_for_goal(goal, Duration::from_secs(20), |_| {})
            .expect("the goal's outcome after the link came back");
        assert_eq!(r.goal_id, goal);
        assert_eq!(r.outcome, OutcomeCode::Succeeded);
    }

    #[test]
    fn over_a_remote_link_that_stays_silent_the_wait_ends_saying_the_goal_runs_on() {
        let goal = goal_id::goal_id(INCARNATION, 3);
        let script = vec![(Duration::ZERO, running(goal, 1))];
        let mut link = DaemonLink::over(Box::new(Scripted::new(true, script)));
        let e = link
            .wait_for_goal(goal, Duration::from_millis(2500), |_| {})
            .unwrap_err();
        assert!(
            matches!(e, LinkError::LinkLost { goal_id, .. } if goal_id == goal),
            "{e}"
        );
        assert!(e
            .to_string()
            .starts_with(&format!("link lost; goal {goal} still running on the arm")));
    }

    #[test]
    fn over_iceoryx2_the_same_silence_means_the_daemon_is_gone() {
        let goal = goal_id::goal_id(INCARNATION, 3);
        let script = vec![
            (Duration::ZERO, running(goal, 1)),
            (Duration::from_millis(2600), ended(goal, 2600)),
        ];
        let mut link = DaemonLink::over(Box::new(Scripted::new(false, script)));
        let e = link
            .wait_for_goal(goal, Duration::from_secs(20), |_| {})
            .unwrap_err();
        assert!(matches!(e, LinkError::DaemonGone { .. }), "{e}");
    }

    #[test]
    fn a_newer_goal_in_the_status_means_ours_ended_unseen() {
        let goal = goal_id::goal_id(INCARNATION, 3);
        let newer = goal_id::goal_id(INCARNATION, 4);
        let script = vec![(Duration::ZERO, ended(newer, 9))];
        let mut link = DaemonLink::over(Box::new(Scripted::new(true, script)));
        let e = link
            .wait_for_goal(goal, Duration::from_secs(5), |_| {})
            .unwrap_err();
        assert!(
            matches!(e, LinkError::Superseded { newer: n, .. } if n == newer),
            "{e}"
        );
    }
}
