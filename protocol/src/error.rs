//! Errors of the wire, one enum per operation.
use thiserror::Error;

// The protocol helper fills these in: OpenError, SendError, ReceiveError, CallError, ...
#[derive(Debug, Error)]
pub enum OpenError {
    #[error("cannot open iceoryx2 {what} `{service}`: {reason}")]
    Service { what: &'static str, service: String, reason: String },
}
