//! The non-fatal fault path: a backend that meets a fault (a latch dropped
//! under load, a drive error) reports it in its measured state, and so in the
//! feedback, and keeps running. Copy and fixed size: no allocation.
use inchworm_protocol::{FaultCode, Reason};

/// A fault as the backend reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BackendFault {
    /// What kind of fault (never [`FaultCode::None`]).
    pub code: FaultCode,
    /// What happened, for a person (truncated to the wire's reason length).
    pub detail: Reason,
}

impl BackendFault {
    /// A fault with its detail text.
    pub fn new(code: FaultCode, detail: &str) -> BackendFault {
        BackendFault {
            code,
            detail: Reason::new(detail),
        }
    }

    /// A fault whose detail is formatted (`format_args!`) without allocating.
    pub fn formatted(code: FaultCode, detail: core::fmt::Arguments<'_>) -> BackendFault {
        BackendFault {
            code,
            detail: Reason::from_fmt(detail),
        }
    }
}
