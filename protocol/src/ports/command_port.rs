//! Commands: request-response from a client (`armctl`) to the daemon's command thread,
//! paired with a `commands/ready` event so the command thread can sleep until a request
//! arrives and still wake on time to check a shutdown flag.
//!
//! Neither side is meant for a real-time loop: the server answers on its own thread and
//! hands goals to the loop elsewhere; the client is a command line.
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::client::Client;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::{ipc, MessagingPattern, PortFactory as _};
use iceoryx2::service::port_factory::request_response::PortFactory;

use crate::error::{CallError, OpenError, ServeError, WaitError};
use crate::payload::{Command, CommandResponse};
use crate::ports::event_service::open_event_service;
use crate::ports::node::{service_name, Node};
use crate::ports::protocol_attribute::{open_failure, version_requirement};
use crate::ports::wait_timeout::listener_timeout;
use crate::PROTOCOL_VERSION;

type CommandService = PortFactory<ipc::Service, Command, (), CommandResponse, ()>;

/// Most command clients (command lines, tests) connected at once.
const MAX_CLIENTS: usize = 16;
/// How often [`CommandClient::call`] looks for the answer.
const ANSWER_POLL_STEP: Duration = Duration::from_micros(200);

fn open_command_service(node: &Node) -> Result<CommandService, OpenError> {
    let service = node.names().commands();
    let name = service_name(&service)?;
    let requirement = version_requirement(node, &service)?;
    node.iceoryx()
        .service_builder(&name)
        .request_response::<Command, CommandResponse>()
        .max_clients(MAX_CLIENTS)
        .max_servers(2)
        .open_or_create_with_attributes(&requirement)
        .map_err(|e| {
            open_failure(
                node,
                "request-response service",
                &service,
                &name,
                MessagingPattern::RequestResponse,
                e.to_string(),
            )
        })
}

/// The daemon's side of the command service: takes [`Command`]s, answers each with one
/// [`CommandResponse`].
///
/// Not `Send`: create it on the command thread. A typical command thread:
/// `while !shutdown { server.serve_for(Duration::from_millis(100), handle)?; }`.
#[derive(Debug)]
pub struct CommandServer {
    server: Server<ipc::Service, Command, (), CommandResponse, ()>,
    listener: Listener<ipc::Service>,
    service: Arc<str>,
    ready_service: Arc<str>,
}

impl CommandServer {
    /// Opens (or creates) the command service of the node's instance and serves it.
    ///
    /// Fails with [`OpenError::Service`] when another live daemon already serves this
    /// instance (two daemons would each get every request).
    pub fn open(node: &Node) -> Result<CommandServer, OpenError> {
        let factory = open_command_service(node)?;
        let service = node.names().commands();
        // A server left behind by a crashed daemon must not count as a live one.
        let _ = factory.try_cleanup_dead_nodes();
        if factory.dynamic_config().number_of_servers() > 0 {
            return Err(OpenError::Service {
                what: "request-response service",
                service,
                reason: format!(
                    "another daemon already serves instance `{}`",
                    node.instance()
                ),
            });
        }
        let server = factory
            .server_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "server",
                service: service.clone(),
                reason: e.to_string(),
            })?;
        let ready_service = node.names().command_events();
        let listener = open_event_service(node, &ready_service)?
            .listener_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "listener",
                service: ready_service.clone(),
                reason: e.to_string(),
            })?;
        Ok(CommandServer {
            server,
            listener,
            service: Arc::from(service.as_str()),
            ready_service: Arc::from(ready_service.as_str()),
        })
    }

    /// Answers every request waiting now with `handler`'s response; returns how many it
    /// answered. Does not block.
    pub fn serve_pending(
        &self,
        mut handler: impl FnMut(&Command) -> CommandResponse,
    ) -> Result<usize, ServeError> {
        let mut served = 0;
        self.serve_pending_or_hold(|cmd| {
            served += 1;
            Answer::Now(handler(cmd))
        })?;
        Ok(served)
    }

    /// [`serve_pending`](Self::serve_pending) for a handler that may answer a
    /// request later: each request it answers [`Answer::Later`] is returned,
    /// held, for [`HeldRequest::answer`]. The client waits for it as for any
    /// answer (up to its own timeout).
    pub fn serve_pending_or_hold(
        &self,
        mut handler: impl FnMut(&Command) -> Answer,
    ) -> Result<Vec<HeldRequest>, ServeError> {
        let mut held = Vec::new();
        loop {
            let request = match self.server.receive() {
                Ok(Some(request)) => request,
                Ok(None) => return Ok(held),
                Err(reason) => {
                    return Err(ServeError::Receive {
                        service: self.service.clone(),
                        reason,
                    })
                }
            };
            let answer = handler(request.payload());
            let request = HeldRequest {
                request,
                service: self.service.clone(),
            };
            match answer {
                Answer::Now(response) => request.answer(response)?,
                Answer::Later => held.push(request),
            }
        }
    }

    /// Sleeps until a client signals a request or `timeout` passes. `true` when requests
    /// are waiting. A signal (SIGINT, SIGTERM) ends the wait early with `false`, so the
    /// caller can check its shutdown flag.
    pub fn wait_for_requests(&self, timeout: Duration) -> Result<bool, ServeError> {
        if self.has_requests() {
            return Ok(true);
        }
        let Some(timeout) = listener_timeout(timeout) else {
            return Ok(false);
        };
        match self.listener.timed_wait(|_| (), timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(self.has_requests()),
            Err(reason) => Err(ServeError::Wait(WaitError::Listen {
                service: self.ready_service.clone(),
                reason,
            })),
        }
    }

    /// [`wait_for_requests`](Self::wait_for_requests) up to `timeout`, then
    /// [`serve_pending`](Self::serve_pending). Returns how many requests it answered.
    pub fn serve_for(
        &self,
        timeout: Duration,
        handler: impl FnMut(&Command) -> CommandResponse,
    ) -> Result<usize, ServeError> {
        self.wait_for_requests(timeout)?;
        self.serve_pending(handler)
    }

    fn has_requests(&self) -> bool {
        // A connection failure here shows up again, with its reason, in `receive`.
        self.server.has_requests().unwrap_or(true)
    }
}

/// What a handler of [`CommandServer::serve_pending_or_hold`] does with a request.
#[derive(Debug, Clone, Copy)]
pub enum Answer {
    Now(CommandResponse),
    /// Keep the request and answer it with [`HeldRequest::answer`].
    Later,
}

/// A request taken but not answered yet; its client is waiting.
#[derive(Debug)]
pub struct HeldRequest {
    request: ActiveRequest<ipc::Service, Command, (), CommandResponse, ()>,
    service: Arc<str>,
}

impl HeldRequest {
    pub fn command(&self) -> &Command {
        self.request.payload()
    }

    /// Sends the answer. A client that gave up waiting is not an error here.
    pub fn answer(self, response: CommandResponse) -> Result<(), ServeError> {
        let slot = self
            .request
            .loan_uninit()
            .map_err(|e| ServeError::Respond {
                service: self.service.clone(),
                reason: e.to_string(),
            })?;
        slot.write_payload(response)
            .send()
            .map(|_| ())
            .map_err(|e| ServeError::Respond {
                service: self.service.clone(),
                reason: e.to_string(),
            })
    }
}

/// How long a client waits for the daemon's answer to a command that is not a goal.
pub const CALL_TIMEOUT: Duration = Duration::from_secs(5);
/// What a goal's answer may take beyond [`CALL_TIMEOUT`] per base: armd plans
/// every step of a goal before it answers (a debug build takes up to a few
/// seconds a step).
const PLAN_ALLOWANCE_PER_STEP: Duration = Duration::from_secs(5);

/// How long to wait for the answer to a goal of `steps` steps, of which the
/// client itself planned the same steps in `planned_s` (0 when it did not).
pub fn goal_call_timeout(steps: usize, planned_s: f64) -> Duration {
    let allowance = PLAN_ALLOWANCE_PER_STEP * steps as u32;
    CALL_TIMEOUT + allowance.max(Duration::from_secs_f64(3.0 * planned_s))
}

/// The client's side of the command service: one [`Command`] in, one
/// [`CommandResponse`] out.
///
/// Not `Send`: create it on the thread that calls.
#[derive(Debug)]
pub struct CommandClient {
    factory: CommandService,
    client: Client<ipc::Service, Command, (), CommandResponse, ()>,
    notifier: Notifier<ipc::Service>,
    instance: String,
    service: String,
}

impl CommandClient {
    /// Opens (or creates) the command service of the node's instance as a client.
    /// Succeeds even when no daemon runs; [`call`](Self::call) then says so.
    pub fn open(node: &Node) -> Result<CommandClient, OpenError> {
        let factory = open_command_service(node)?;
        let service = node.names().commands();
        let client = factory
            .client_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "client",
                service: service.clone(),
                reason: e.to_string(),
            })?;
        let ready_service = node.names().command_events();
        let notifier = open_event_service(node, &ready_service)?
            .notifier_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "notifier",
                service: ready_service.clone(),
                reason: e.to_string(),
            })?;
        Ok(CommandClient {
            factory,
            client,
            notifier,
            instance: node.instance().to_string(),
            service,
        })
    }

    /// Whether a daemon serves this instance now.
    pub fn daemon_present(&self) -> bool {
        let _ = self.factory.try_cleanup_dead_nodes();
        self.factory.dynamic_config().number_of_servers() > 0
    }

    /// Sends `command` and waits up to `timeout` for the daemon's answer.
    ///
    /// [`CallError::NoDaemon`] comes at once when no daemon serves the instance;
    /// [`CallError::Timeout`] when one took the request but did not answer in time.
    pub fn call(&self, command: &Command, timeout: Duration) -> Result<CommandResponse, CallError> {
        if !self.daemon_present() {
            return Err(CallError::NoDaemon {
                instance: self.instance.clone(),
            });
        }
        let request = self.client.loan_uninit().map_err(|e| CallError::Send {
            service: self.service.clone(),
            reason: e.to_string(),
        })?;
        let pending = request
            .write_payload(*command)
            .send()
            .map_err(|e| CallError::Send {
                service: self.service.clone(),
                reason: e.to_string(),
            })?;
        if pending.number_of_server_connections() == 0 {
            return Err(CallError::NoDaemon {
                instance: self.instance.clone(),
            });
        }
        // The request is delivered; a lost wake-up only delays the daemon until its next
        // timed wake, so a failed notify is not an error of the call.
        let _ = self.notifier.notify();

        let deadline = Instant::now() + timeout;
        loop {
            let response = pending.receive().map_err(|reason| CallError::Receive {
                service: self.service.clone(),
                reason,
            })?;
            if let Some(response) = response {
                let answer = *response.payload();
                if answer.version != PROTOCOL_VERSION {
                    return Err(CallError::VersionMismatch {
                        instance: self.instance.clone(),
                        ours: PROTOCOL_VERSION,
                        theirs: answer.version,
                    });
                }
                return Ok(answer);
            }
            if !pending.is_connected() && !pending.has_response() {
                return Err(CallError::Unanswered {
                    instance: self.instance.clone(),
                });
            }
            if Instant::now() >= deadline {
                return Err(CallError::Timeout {
                    instance: self.instance.clone(),
                    after: timeout,
                });
            }
            std::thread::sleep(ANSWER_POLL_STEP);
        }
    }
}
