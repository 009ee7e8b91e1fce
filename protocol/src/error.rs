//! Errors of the wire, one enum per operation.
//!
//! Errors that a real-time port can return ([`SendError`], [`ReceiveError`],
//! [`NotifyError`], [`WaitError`]) carry the service name as an [`Arc<str>`] the port
//! made when it was opened, and iceoryx2's own `Copy` error codes: building one clones
//! an `Arc`, it never allocates. They format their message only when displayed.
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::{LoanError, ReceiveError as PortReceiveError, SendError as PortSendError};

/// Opening a node, a service or a port failed.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The iceoryx2 node of this process could not be created.
    #[error("cannot start an iceoryx2 node for instance `{instance}`: {reason}")]
    Node {
        /// The instance the node was for.
        instance: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// A name is not a valid iceoryx2 service, node or attribute name.
    #[error("`{name}` is not a valid iceoryx2 {what} name: {reason}")]
    InvalidName {
        /// Which kind of name (service, node, attribute).
        what: &'static str,
        /// The offending name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The service exists but was created by a peer that speaks another protocol version.
    #[error(
        "service `{service}` speaks Inchworm protocol version {theirs}, this program speaks \
         version {ours}: run the same Inchworm version on both sides, or stop the other \
         processes of this instance and start again"
    )]
    VersionMismatch {
        /// The service that was opened.
        service: String,
        /// Our [`PROTOCOL_VERSION`](crate::PROTOCOL_VERSION).
        ours: u32,
        /// The peer's version as found in the service's attributes (`none` if it has none).
        theirs: String,
    },
    /// The service could not be opened or created for another reason.
    #[error("cannot open iceoryx2 {what} `{service}`: {reason}")]
    Service {
        /// The messaging pattern (publish-subscribe, event, request-response).
        what: &'static str,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The service opened, but a port on it could not be created.
    #[error("cannot create the {what} port on `{service}`: {reason}")]
    Port {
        /// Which port (publisher, subscriber, notifier, listener, server, client).
        what: &'static str,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// Publishing a sample failed.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// No shared-memory sample could be loaned (all are in flight, or memory is out).
    #[error("cannot loan a sample on `{service}`: {reason}")]
    Loan {
        /// The service name.
        service: Arc<str>,
        /// iceoryx2's reason.
        reason: LoanError,
    },
    /// The sample could not be delivered.
    #[error("cannot deliver a sample on `{service}`: {reason}")]
    Deliver {
        /// The service name.
        service: Arc<str>,
        /// iceoryx2's reason.
        reason: PortSendError,
    },
}

/// Taking a sample from a subscriber failed.
#[derive(Debug, thiserror::Error)]
pub enum ReceiveError {
    /// iceoryx2 could not hand out a sample.
    #[error("cannot receive from `{service}`: {reason}")]
    Receive {
        /// The service name.
        service: Arc<str>,
        /// iceoryx2's reason.
        reason: PortReceiveError,
    },
}

/// Signalling an event failed.
#[derive(Debug, thiserror::Error)]
pub enum NotifyError {
    /// The notifier could not signal its listeners.
    #[error("cannot notify the listeners of `{service}`: {reason}")]
    Notify {
        /// The event service name.
        service: Arc<str>,
        /// iceoryx2's reason.
        reason: NotifierNotifyError,
    },
}

/// Waiting for an event or a sample failed.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    /// The listener could not wait.
    #[error("cannot wait for events on `{service}`: {reason}")]
    Listen {
        /// The event service name.
        service: Arc<str>,
        /// iceoryx2's reason.
        reason: ListenerWaitError,
    },
    /// The wait woke up, but taking the sample failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
}

/// Serving command requests failed.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// A request could not be taken from the server port.
    #[error("cannot take a command request on `{service}`: {reason}")]
    Receive {
        /// The request-response service name.
        service: Arc<str>,
        /// iceoryx2's reason.
        reason: PortReceiveError,
    },
    /// The response could not be loaned or sent back to the client.
    #[error("cannot answer a command on `{service}`: {reason}")]
    Respond {
        /// The request-response service name.
        service: Arc<str>,
        /// iceoryx2's reason, as text.
        reason: String,
    },
    /// Waiting for requests failed.
    #[error(transparent)]
    Wait(#[from] WaitError),
}

/// A command call from a client failed.
#[derive(Debug, thiserror::Error)]
pub enum CallError {
    /// No daemon serves this instance.
    #[error(
        "no daemon is running for instance `{instance}` (start `armd --instance {instance}`, \
         or pass the `--instance` the daemon was started with)"
    )]
    NoDaemon {
        /// The instance that was asked.
        instance: String,
    },
    /// The daemon took the request but no answer came in time.
    #[error("the daemon of instance `{instance}` did not answer within {after:?}")]
    Timeout {
        /// The instance that was asked.
        instance: String,
        /// How long the call waited.
        after: Duration,
    },
    /// The daemon dropped the request without an answer (it stopped or refused it).
    #[error("the daemon of instance `{instance}` dropped the request without answering")]
    Unanswered {
        /// The instance that was asked.
        instance: String,
    },
    /// The answer came from a daemon that speaks another protocol version.
    #[error(
        "the daemon of instance `{instance}` answered in protocol version {theirs}, \
         this program speaks version {ours}"
    )]
    VersionMismatch {
        /// The instance that was asked.
        instance: String,
        /// Our protocol version.
        ours: u32,
        /// The version in the daemon's response.
        theirs: u32,
    },
    /// The request could not be sent.
    #[error("cannot send the command on `{service}`: {reason}")]
    Send {
        /// The request-response service name.
        service: String,
        /// iceoryx2's reason, as text.
        reason: String,
    },
    /// The response could not be received.
    #[error("cannot receive the daemon's answer on `{service}`: {reason}")]
    Receive {
        /// The request-response service name.
        service: String,
        /// iceoryx2's reason.
        reason: PortReceiveError,
    },
}
