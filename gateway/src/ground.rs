//! The ground end of the link (`armctl --connect`): a zenoh client of armgw that
//! follows the status and sends commands on the console's role key.
use crate::keys::{KeyError, Keys};
use crate::roles::{role_list, Role};
use crate::wire::{
    encode, unix_now_ns, CommandReply, CommandRequest, EventMessage, GatewayFailure,
    StatusEnvelope, WireError,
};
use crate::zenoh_config::{ground_config, ConfigError, Security};
use crossbeam::channel::{unbounded, RecvTimeoutError};
use inchworm_protocol::{Command, CommandResponse};
use std::time::{Duration, Instant};
use thiserror::Error;
use zenoh::handlers::{FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::Wait;

/// How long the first connection to armgw is tried.
pub const OPEN_TIMEOUT: Duration = Duration::from_secs(5);
/// Margin of a query's zenoh timeout over the daemon's own wait, for the link.
const QUERY_MARGIN: Duration = Duration::from_secs(2);

#[derive(Debug, Error)]
pub enum GroundError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Key(#[from] KeyError),
    #[error("cannot connect to armgw at {locator} (is armgw listening there, and does it trust this certificate?)")]
    Open {
        locator: String,
        #[source]
        source: zenoh::Error,
    },
    #[error("cannot subscribe to {key} at {locator}")]
    Subscribe {
        locator: String,
        key: String,
        #[source]
        source: zenoh::Error,
    },
    #[error("cannot send a query to armgw at {locator}")]
    Query {
        locator: String,
        #[source]
        source: zenoh::Error,
    },
    #[error("no answer from armgw at {locator} within {timeout_s:.1} s: the link is down, or this certificate has no role in armgw's roles file")]
    NoAnswer { locator: String, timeout_s: f64 },
    #[error("connected to {locator}, but no status from armgw came within {timeout_s:.1} s: is armgw serving this --instance there, and does this certificate have a role in its roles file?")]
    Silent { locator: String, timeout_s: f64 },
    #[error("refused by armgw at {locator}: {command} needs role {needs}; this certificate has role {role}")]
    Refused {
        locator: String,
        command: String,
        role: Role,
        needs: String,
    },
    #[error("armgw at {locator}: {failure}")]
    Gateway {
        locator: String,
        failure: GatewayFailure,
    },
    #[error("from armgw at {locator}: {source}")]
    Wire { locator: String, source: WireError },
}

/// A status envelope as the ground received it.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    pub envelope: StatusEnvelope,
    pub received_at: Instant,
    /// The status's age when it arrived: its age at the gateway plus the transit
    /// by the two hosts' CLOCK_REALTIME (0 when the ground's clock is behind).
    pub age_on_arrival: Duration,
}

impl Received {
    /// The status's age now.
    pub fn age(&self) -> Duration {
        self.age_on_arrival + self.received_at.elapsed()
    }
}

pub struct GroundLink {
    locator: String,
    keys: Keys,
    session: zenoh::Session,
    status: Subscriber<RingChannelHandler<Sample>>,
    newest: Option<Received>,
}

impl GroundLink {
    /// Connects to armgw at `locator` for instance `instance`; fails when the first
    /// connection cannot be made within [`OPEN_TIMEOUT`] (a certificate armgw does
    /// not trust ends here).
    pub fn connect(
        locator: &str,
        instance: &str,
        security: &Security,
    ) -> Result<GroundLink, GroundError> {
        let keys = Keys::new(instance)?;
        let config = ground_config(locator, security, OPEN_TIMEOUT.as_millis() as u64)?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|source| GroundError::Open {
                locator: locator.to_string(),
                source,
            })?;
        let status = session
            .declare_subscriber(keys.status())
            .with(RingChannel::new(1))
            .wait()
            .map_err(|source| GroundError::Subscribe {
                locator: locator.to_string(),
                key: keys.status(),
                source,
            })?;
        let mut link = GroundLink {
            locator: locator.to_string(),
            keys,
            session,
            status,
            newest: None,
        };
        // The first envelope proves the route to armgw: its queryables were declared
        // before its publisher, so a command sent after it finds them. A query sent
        // sooner ends at once with no reply.
        if first_envelope(&mut link, OPEN_TIMEOUT)?.is_none() {
            return Err(GroundError::Silent {
                locator: locator.to_string(),
                timeout_s: OPEN_TIMEOUT.as_secs_f64(),
            });
        }
        Ok(link)
    }

    pub fn locator(&self) -> &str {
        &self.locator
    }

    /// Follows the daemon's events (goal finished, latched, unlatched, fault) from now on.
    pub fn watch_events(&self) -> Result<EventWatch, GroundError> {
        let events = self
            .session
            .declare_subscriber(self.keys.events())
            .wait()
            .map_err(|source| GroundError::Subscribe {
                locator: self.locator.clone(),
                key: self.keys.events(),
                source,
            })?;
        Ok(EventWatch {
            locator: self.locator.clone(),
            events,
        })
    }

    /// The newest envelope taken so far, without taking more.
    pub fn newest(&self) -> Option<&Received> {
        self.newest.as_ref()
    }

    /// The newest envelope received so far (`None` before the first), after taking
    /// what arrived since the last call.
    pub fn poll(&mut self) -> Result<Option<&Received>, GroundError> {
        if let Ok(Some(sample)) = self.status.try_recv() {
            let received_at = Instant::now();
            let envelope =
                StatusEnvelope::decode(&sample.payload().to_bytes()).map_err(|source| {
                    GroundError::Wire {
                        locator: self.locator.clone(),
                        source,
                    }
                })?;
            let transit = unix_now_ns().saturating_sub(envelope.sent_unix_ns);
            let age_on_arrival =
                Duration::from_nanos(envelope.age_at_gateway_ns.saturating_add(transit));
            self.newest = Some(Received {
                envelope,
                received_at,
                age_on_arrival,
            });
        }
        Ok(self.newest.as_ref())
    }

    /// Sends `command` and waits up to `timeout` (plus a margin for the link) for the
    /// daemon's answer. The request goes to every role's key at once: armgw's access
    /// control lets through only the one of this certificate's role, so the console
    /// need not know its role, and armgw knows it from the key.
    pub fn call(
        &self,
        command: &Command,
        timeout: Duration,
    ) -> Result<CommandResponse, GroundError> {
        let request = encode(&CommandRequest::new(*command, timeout.as_millis() as u64));
        let wait = timeout + QUERY_MARGIN;
        let (tx, rx) = unbounded();
        for role in Role::ALL {
            let tx = tx.clone();
            self.session
                .get(self.keys.command(role))
                .payload(request.clone())
                .timeout(wait)
                .callback(move |reply| {
                    if let Ok(sample) = reply.result() {
                        let _ = tx.send(sample.payload().to_bytes().into_owned());
                    }
                })
                .wait()
                .map_err(|source| GroundError::Query {
                    locator: self.locator.clone(),
                    source,
                })?;
        }
        drop(tx);
        let bytes = match rx.recv_timeout(wait) {
            Ok(bytes) => bytes,
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                return Err(GroundError::NoAnswer {
                    locator: self.locator.clone(),
                    timeout_s: wait.as_secs_f64(),
                })
            }
        };
        let wire = |source| GroundError::Wire {
            locator: self.locator.clone(),
            source,
        };
        match CommandReply::decode(&bytes).map_err(wire)? {
            CommandReply::Daemon(response) => Ok(response),
            CommandReply::Refused {
                command,
                role,
                needs,
            } => Err(GroundError::Refused {
                locator: self.locator.clone(),
                command,
                role,
                needs: role_list(&needs),
            }),
            CommandReply::Failed(failure) => Err(GroundError::Gateway {
                locator: self.locator.clone(),
                failure,
            }),
        }
    }
}

/// The daemon's events as they come, in order (a queue: none is dropped on the ground).
pub struct EventWatch {
    locator: String,
    events: Subscriber<FifoChannelHandler<Sample>>,
}

impl EventWatch {
    /// The next event that has arrived, if any.
    pub fn try_next(&self) -> Result<Option<EventMessage>, GroundError> {
        match self.events.try_recv() {
            Ok(Some(sample)) => EventMessage::decode(&sample.payload().to_bytes())
                .map(Some)
                .map_err(|source| GroundError::Wire {
                    locator: self.locator.clone(),
                    source,
                }),
            _ => Ok(None),
        }
    }
}

/// Waits up to `limit` for the first envelope (a status or a heartbeat).
pub fn first_envelope(
    link: &mut GroundLink,
    limit: Duration,
) -> Result<Option<Received>, GroundError> {
    let start = Instant::now();
    loop {
        if let Some(r) = link.poll()? {
            return Ok(Some(r.clone()));
        }
        if start.elapsed() >= limit {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
