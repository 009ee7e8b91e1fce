//! What crosses hosts: the messages on the zenoh keys, postcard-encoded. The daemon's own
//! payloads (`Status`, `Command`, `CommandResponse`) travel inside them as they are.
use crate::roles::Role;
use inchworm_protocol::{Command, CommandResponse, Status, PROTOCOL_VERSION};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use thiserror::Error;

/// On `inchworm/<instance>/status`: each new status, and a heartbeat every
/// [`HEARTBEAT`](crate::HEARTBEAT) with the newest one, so the ground tells a silent
/// daemon (present, old status) from a lost link (nothing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatusEnvelope {
    pub protocol_version: u32,
    /// Counts every envelope the gateway sent (heartbeats too).
    pub seq: u64,
    /// The gateway's CLOCK_REALTIME when it sent this (ns since 1970).
    pub sent_unix_ns: u64,
    /// The daemon's command service is there.
    pub daemon_present: bool,
    /// Age of `status` when the gateway sent it: the gateway's CLOCK_MONOTONIC less the
    /// status's `published_ns` (both of the arm's host).
    pub age_at_gateway_ns: u64,
    /// The newest status the gateway has (none before the first).
    pub status: Option<Status>,
}

/// On `inchworm/<instance>/events`: a daemon event, by name.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EventMessage {
    pub protocol_version: u32,
    pub seq: u64,
    pub sent_unix_ns: u64,
    /// `goal_finished`, `latched`, `unlatched`, `fault` (status updates are not sent).
    pub event: String,
}

/// A query's payload on `inchworm/<instance>/command/<role>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandRequest {
    pub protocol_version: u32,
    /// How long the gateway waits for the daemon's answer (capped by the gateway).
    pub timeout_ms: u64,
    pub command: Command,
}

/// The gateway's reply to a [`CommandRequest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CommandReply {
    /// The daemon's answer, as it gave it.
    Daemon(CommandResponse),
    /// The gateway refused: the console's role may not send this command.
    Refused {
        command: String,
        role: Role,
        needs: Vec<Role>,
    },
    /// The gateway could not get an answer from the daemon.
    Failed(GatewayFailure),
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Error)]
pub enum GatewayFailure {
    #[error("no daemon answers on the arm's host (armgw runs; start armd there)")]
    NoDaemon,
    #[error("the daemon did not answer armgw within {timeout_ms} ms")]
    Timeout { timeout_ms: u64 },
    #[error("armgw's call to the daemon failed: {0}")]
    Call(String),
    #[error("armgw has {0} requests waiting already; try again")]
    Busy(usize),
    #[error("armgw cannot read this request: {0}")]
    Malformed(String),
}

#[derive(Debug, Error)]
pub enum WireError {
    #[error("cannot read a {what} from armgw: {source}")]
    Decode {
        what: &'static str,
        source: postcard::Error,
    },
    #[error("armgw speaks protocol version {theirs}, this build {ours}: run the same version on both hosts")]
    Version { theirs: u32, ours: u32 },
}

/// Encodes a message (postcard; cannot fail for these types).
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    postcard::to_allocvec(message).expect("postcard encodes every wire message")
}

fn decode<T: DeserializeOwned>(what: &'static str, bytes: &[u8]) -> Result<T, WireError> {
    postcard::from_bytes(bytes).map_err(|source| WireError::Decode { what, source })
}

fn same_version(theirs: u32) -> Result<(), WireError> {
    if theirs != PROTOCOL_VERSION {
        return Err(WireError::Version {
            theirs,
            ours: PROTOCOL_VERSION,
        });
    }
    Ok(())
}

impl StatusEnvelope {
    /// Decodes and checks the version. The status inside is checked by the reader
    /// ([`Status::validate`]), as a local status is.
    pub fn decode(bytes: &[u8]) -> Result<StatusEnvelope, WireError> {
        let e: StatusEnvelope = decode("status", bytes)?;
        same_version(e.protocol_version)?;
        Ok(e)
    }
}

impl EventMessage {
    pub fn decode(bytes: &[u8]) -> Result<EventMessage, WireError> {
        let e: EventMessage = decode("event", bytes)?;
        same_version(e.protocol_version)?;
        Ok(e)
    }
}

impl CommandRequest {
    pub fn new(command: Command, timeout_ms: u64) -> CommandRequest {
        CommandRequest {
            protocol_version: PROTOCOL_VERSION,
            timeout_ms,
            command,
        }
    }
    pub fn decode(bytes: &[u8]) -> Result<CommandRequest, WireError> {
        let r: CommandRequest = decode("command", bytes)?;
        same_version(r.protocol_version)?;
        Ok(r)
    }
}

impl CommandReply {
    pub fn decode(bytes: &[u8]) -> Result<CommandReply, WireError> {
        let reply: CommandReply = decode("reply", bytes)?;
        if let CommandReply::Daemon(r) = &reply {
            same_version(r.version)?;
        }
        Ok(reply)
    }
}

/// CLOCK_REALTIME now (ns since 1970); 0 if the clock is before 1970.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_protocol::{Name, Reason};

    #[test]
    fn a_status_crosses_whole_and_a_wrong_version_is_refused() {
        let mut status = Status {
            tick: 123_456,
            missed_deadlines: 7,
            last_goal_id: 0xABCD_0000_0000_0002,
            support_roll: -0.125,
            target_base: Name::new("wall"),
            last_reason: Reason::new("stopped by request"),
            published_ns: 42,
            ..Status::empty()
        };
        status.q[3] = 1.0 / 3.0;
        let envelope = StatusEnvelope {
            protocol_version: PROTOCOL_VERSION,
            seq: 9,
            sent_unix_ns: 1,
            daemon_present: true,
            age_at_gateway_ns: 5,
            status: Some(status),
        };
        let bytes = encode(&envelope);
        assert_eq!(StatusEnvelope::decode(&bytes).unwrap(), envelope);

        let other = StatusEnvelope {
            protocol_version: PROTOCOL_VERSION + 1,
            ..envelope
        };
        assert!(matches!(
            StatusEnvelope::decode(&encode(&other)),
            Err(WireError::Version { .. })
        ));
        assert!(matches!(
            StatusEnvelope::decode(&bytes[..bytes.len() / 2]),
            Err(WireError::Decode { .. })
        ));
    }

    #[test]
    fn a_command_and_its_replies_round_trip() {
        let walk = Command::walk(&["wall", "ceiling"]).unwrap();
        let req = CommandRequest::new(walk, 5000);
        assert_eq!(CommandRequest::decode(&encode(&req)).unwrap(), req);
        for reply in [
            CommandReply::Daemon(CommandResponse::accepted(77)),
            CommandReply::Refused {
                command: "step".into(),
                role: Role::Monitor,
                needs: vec![Role::Operator],
            },
            CommandReply::Failed(GatewayFailure::Timeout { timeout_ms: 10 }),
        ] {
            assert_eq!(CommandReply::decode(&encode(&reply)).unwrap(), reply);
        }
    }

    #[test]
    fn a_name_longer_than_its_field_is_refused_not_cut() {
        // A peer that sent a 40-byte base name (a field of 32) is not this version.
        #[derive(Serialize)]
        struct Text<'a>(&'a str);
        let bytes = encode(&Text(&"x".repeat(40)));
        assert!(postcard::from_bytes::<Name>(&bytes).is_err());
        let bytes = encode(&Text("wall"));
        assert_eq!(
            postcard::from_bytes::<Name>(&bytes).unwrap().as_str(),
            "wall"
        );
    }
}
