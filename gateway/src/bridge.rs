//! armgw's work: the daemon's status and events from iceoryx2 onto zenoh, and the
//! commands of the ground consoles from a zenoh queryable to the daemon's command
//! service. It is one more local client of the daemon: the loop never knows of it.
use crate::keys::Keys;
use crate::roles::Role;
use crate::wire::{
    encode, unix_now_ns, CommandReply, CommandRequest, EventMessage, GatewayFailure, StatusEnvelope,
};
use crossbeam::channel::{bounded, Receiver, RecvTimeoutError, Sender, TrySendError};
use inchworm_protocol::{
    monotonic_ns, CallError, CommandClient, DaemonEvent, EventListener, Node, OpenError, Status,
    TopicSubscriber, PROTOCOL_VERSION,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use thiserror::Error;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::Wait;

/// A heartbeat (the newest status again, with its age) goes out at least this often.
pub const HEARTBEAT: Duration = Duration::from_millis(100);
/// How often the bridge looks for a new status (the daemon publishes every 10 ms).
const STATUS_POLL: Duration = Duration::from_millis(1);
/// Threads that call the daemon for the consoles: a goal's call waits for its plan,
/// so a stop from another console must not wait behind it.
const COMMAND_WORKERS: usize = 4;
/// Requests waiting for a worker; beyond, a request is refused busy at once.
const COMMAND_QUEUE: usize = 32;
/// Longest wait for the daemon's answer to one request, whatever the console asked.
const CALL_TIMEOUT_MAX: Duration = Duration::from_secs(600);

#[derive(Debug, Error)]
pub enum BridgeError {
    #[error("armgw cannot open the daemon's iceoryx2 ports on instance `{instance}`")]
    Local {
        instance: String,
        #[source]
        source: OpenError,
    },
    #[error("armgw cannot declare `{key}` on zenoh")]
    Declare {
        key: String,
        #[source]
        source: zenoh::Error,
    },
    #[error("armgw's command worker cannot start")]
    Spawn(#[source] std::io::Error),
    #[error("armgw's command worker ended before it was ready")]
    WorkerLost,
}

/// Runs the bridge on `session` until `shutdown` is set.
pub fn run(
    session: &zenoh::Session,
    instance: &str,
    keys: &Keys,
    shutdown: &Arc<AtomicBool>,
) -> Result<(), BridgeError> {
    let local = |source| BridgeError::Local {
        instance: instance.to_string(),
        source,
    };
    let declare = |key: &str, source| BridgeError::Declare {
        key: key.to_string(),
        source,
    };
    let node = Node::open_named(instance, "armgw").map_err(local)?;
    let status_in = TopicSubscriber::<Status>::open(&node).map_err(local)?;
    let events_in = EventListener::open(&node).map_err(local)?;
    let presence = CommandClient::open(&node).map_err(local)?;

    // A status is worth only its newest value: a slow link drops, never blocks.
    let status_out = session
        .declare_publisher(keys.status())
        .congestion_control(CongestionControl::Drop)
        .express(true)
        .wait()
        .map_err(|e| declare(&keys.status(), e))?;
    let events_out = session
        .declare_publisher(keys.events())
        .congestion_control(CongestionControl::Drop)
        .wait()
        .map_err(|e| declare(&keys.events(), e))?;

    let (requests, queue) = bounded::<(Role, Query)>(COMMAND_QUEUE);
    let mut queryables = Vec::new();
    for role in Role::ALL {
        let key = keys.command(role);
        let requests = requests.clone();
        let q = session
            .declare_queryable(&key)
            .callback(move |query| enqueue(&requests, role, query))
            .wait()
            .map_err(|e| declare(&key, e))?;
        queryables.push(q);
    }
    let workers = start_workers(instance, &queue, shutdown)?;

    let mut newest: Option<Status> = None;
    let mut seq = 0u64;
    let mut last_sent: Option<Instant> = None;
    let mut event_seq = 0u64;
    let mut present = (false, None::<Instant>);
    while !shutdown.load(Ordering::Relaxed) {
        // Asked at the heartbeat's pace: the question cleans up dead iceoryx2 nodes.
        if present.1.is_none_or(|t| t.elapsed() >= HEARTBEAT) {
            present = (presence.daemon_present(), Some(Instant::now()));
        }
        let fresh = match status_in.latest() {
            Ok(Some(s)) if Some(s) != newest => {
                newest = Some(s);
                true
            }
            _ => false,
        };
        if fresh || last_sent.is_none_or(|t| t.elapsed() >= HEARTBEAT) {
            let envelope = StatusEnvelope {
                protocol_version: PROTOCOL_VERSION,
                seq,
                sent_unix_ns: unix_now_ns(),
                daemon_present: present.0,
                age_at_gateway_ns: newest
                    .map_or(0, |s| monotonic_ns().saturating_sub(s.published_ns)),
                status: newest,
            };
            // A put fails only when the session closes; the loop ends with it.
            let _ = status_out.put(encode(&envelope)).wait();
            seq += 1;
            last_sent = Some(Instant::now());
        }
        while let Ok(Some(event)) = events_in.try_wait() {
            let Some(name) = event_name(event) else {
                continue;
            };
            let message = EventMessage {
                protocol_version: PROTOCOL_VERSION,
                seq: event_seq,
                sent_unix_ns: unix_now_ns(),
                event: name.to_string(),
            };
            let _ = events_out.put(encode(&message)).wait();
            event_seq += 1;
        }
        std::thread::sleep(STATUS_POLL);
    }
    drop(queryables);
    for w in workers {
        let _ = w.join();
    }
    Ok(())
}

/// The events that cross (a status update is the status itself).
fn event_name(event: DaemonEvent) -> Option<&'static str> {
    match event {
        DaemonEvent::GoalFinished => Some("goal_finished"),
        DaemonEvent::Latched => Some("latched"),
        DaemonEvent::Unlatched => Some("unlatched"),
        DaemonEvent::Fault => Some("fault"),
        DaemonEvent::StatusUpdated => None,
    }
}

fn reply(query: &Query, answer: &CommandReply) {
    if let Err(e) = query.reply(query.key_expr().clone(), encode(answer)).wait() {
        eprintln!("armgw: cannot reply on {}: {e}", query.key_expr());
    }
}

/// The queryable's callback (zenoh's thread): hand the query to a worker, or refuse
/// it at once when every worker is busy and the queue is full.
fn enqueue(requests: &Sender<(Role, Query)>, role: Role, query: Query) {
    match requests.try_send((role, query)) {
        Ok(()) => {}
        Err(TrySendError::Full((_, query)) | TrySendError::Disconnected((_, query))) => {
            reply(
                &query,
                &CommandReply::Failed(GatewayFailure::Busy(COMMAND_QUEUE)),
            );
        }
    }
}

fn start_workers(
    instance: &str,
    queue: &Receiver<(Role, Query)>,
    shutdown: &Arc<AtomicBool>,
) -> Result<Vec<std::thread::JoinHandle<()>>, BridgeError> {
    let mut workers = Vec::new();
    for n in 0..COMMAND_WORKERS {
        let (name, queue, shutdown) = (instance.to_string(), queue.clone(), shutdown.clone());
        let (ready_tx, ready_rx) = bounded::<Result<(), OpenError>>(1);
        let handle = std::thread::Builder::new()
            .name(format!("armgw-cmd{n}"))
            .spawn(move || {
                // iceoryx2 ports are not Send: each worker opens its own client.
                let opened = Node::open_named(&name, "armgw-cmd")
                    .and_then(|node| CommandClient::open(&node).map(|c| (node, c)));
                let (_node, client) = match opened {
                    Ok(pair) => {
                        let _ = ready_tx.send(Ok(()));
                        pair
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                while !shutdown.load(Ordering::Relaxed) {
                    match queue.recv_timeout(Duration::from_millis(100)) {
                        Ok((role, query)) => {
                            let answer = serve(&client, role, &query);
                            reply(&query, &answer);
                        }
                        Err(RecvTimeoutError::Timeout) => {}
                        Err(RecvTimeoutError::Disconnected) => return,
                    }
                }
            })
            .map_err(BridgeError::Spawn)?;
        ready_rx
            .recv()
            .map_err(|_| BridgeError::WorkerLost)?
            .map_err(|source| BridgeError::Local {
                instance: instance.to_string(),
                source,
            })?;
        workers.push(handle);
    }
    Ok(workers)
}

/// One console's request: the role its key proves, checked against the command
/// (`Role::may`), then the daemon's answer.
fn serve(client: &CommandClient, role: Role, query: &Query) -> CommandReply {
    let Some(payload) = query.payload() else {
        return CommandReply::Failed(GatewayFailure::Malformed("no payload".into()));
    };
    let request = match CommandRequest::decode(&payload.to_bytes()) {
        Ok(r) => r,
        Err(e) => return CommandReply::Failed(GatewayFailure::Malformed(e.to_string())),
    };
    let Some(kind) = request.command.kind() else {
        return CommandReply::Failed(GatewayFailure::Malformed(format!(
            "unknown command kind {}",
            request.command.kind
        )));
    };
    if !role.may(kind) {
        eprintln!("armgw: refused {} from a {role} console", kind.name());
        return CommandReply::Refused {
            command: kind.name().to_string(),
            role,
            needs: Role::allowed_for(kind),
        };
    }
    let timeout = Duration::from_millis(request.timeout_ms).min(CALL_TIMEOUT_MAX);
    match client.call(&request.command, timeout) {
        Ok(response) => CommandReply::Daemon(response),
        Err(CallError::NoDaemon { .. }) => CommandReply::Failed(GatewayFailure::NoDaemon),
        Err(CallError::Timeout { .. }) => CommandReply::Failed(GatewayFailure::Timeout {
            timeout_ms: timeout.as_millis() as u64,
        }),
        Err(other) => CommandReply::Failed(GatewayFailure::Call(other.to_string())),
    }
}
