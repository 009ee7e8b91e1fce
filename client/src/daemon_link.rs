//! A client's connection to a running daemon: commands, status, outcomes.
use inchworm_protocol::{
    goal_id, AbortCause, CallError, Command, CommandClient, CommandResponse, Node, OutcomeCode,
    Status, TopicSubscriber,
};
use std::time::{Duration, Instant};
use thiserror::Error;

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

pub struct DaemonLink {
    instance: String,
    client: CommandClient,
    status: TopicSubscriber<Status>,
    newest: Option<Status>,
    // The node must outlive its ports.
    _node: Node,
}

impl DaemonLink {
    pub fn open(instance: &str) -> Result<DaemonLink, LinkError> {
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
        Ok(DaemonLink {
            instance: instance.to_string(),
            client,
            status,
            newest: None,
            _node: node,
        })
    }

    /// Whether a daemon serves commands on this instance.
    pub fn daemon_present(&self) -> bool {
        self.client.daemon_present()
    }

    pub fn instance(&self) -> &str {
        &self.instance
    }

    pub fn call(&self, cmd: &Command, timeout: Duration) -> Result<CommandResponse, LinkError> {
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

    /// The newest status received since the last call, checked
    /// ([`Status::validate`]) before anything reads it.
    fn receive(&mut self) -> Result<Option<Status>, LinkError> {
        let Ok(Some(s)) = self.status.latest() else {
            return Ok(None);
        };
        s.validate().map_err(|source| LinkError::BadStatus {
            instance: self.instance.clone(),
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
                        instance: self.instance.clone(),
                        timeout_s: timeout.as_secs_f64(),
                    }),
                };
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Follows the daemon's status until goal `goal_id` ends; `on_status` sees every new status.
    pub fn wait_for_goal(
        &mut self,
        goal_id: u64,
        timeout: Duration,
        mut on_status: impl FnMut(&Status),
    ) -> Result<GoalResult, LinkError> {
        let start = Instant::now();
        let mut last_tick = None;
        let mut last_news = Instant::now();
        loop {
            if let Some(s) = self.receive()? {
                if !goal_id::issued_by(goal_id, s.daemon_incarnation) {
                    return Err(LinkError::DaemonRestarted {
                        instance: self.instance.clone(),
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
            }
            if start.elapsed() >= timeout {
                return Err(LinkError::Timeout {
                    instance: self.instance.clone(),
                    timeout_s: timeout.as_secs_f64(),
                });
            }
            if last_news.elapsed() >= STATUS_SILENCE {
                return Err(LinkError::DaemonGone {
                    instance: self.instance.clone(),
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
