//! The protocol version as an iceoryx2 service attribute: defined on create, required on
//! open, and read back to explain a mismatch.
//!
//! Every service an Inchworm port opens is opened with `open_or_create_with_attributes`
//! and an [`AttributeVerifier`] requiring `inchworm.protocol_version = <version>`. When the
//! service does not exist yet, iceoryx2 creates it with that attribute defined; when it
//! exists, iceoryx2 refuses to open it unless the attribute matches. On any open failure
//! the service's static details are read: if they carry another version (or none), the
//! caller gets [`OpenError::VersionMismatch`] naming both versions instead of iceoryx2's
//! generic error code.
use iceoryx2::prelude::{
    ipc, AttributeVerifier, MessagingPattern, SemanticString, Service, ServiceName,
};
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};

use crate::error::OpenError;
use crate::ports::node::Node;

/// The service attribute that carries the protocol version.
pub const PROTOCOL_VERSION_ATTRIBUTE: &str = "inchworm.protocol_version";

fn key() -> AttributeKey {
    // Constant, short, non-empty: always a valid key.
    AttributeKey::new(PROTOCOL_VERSION_ATTRIBUTE.as_bytes())
        .expect("the protocol version attribute key is valid")
}

/// The requirement `inchworm.protocol_version = <node's version>`.
pub(crate) fn version_requirement(
    node: &Node,
    service: &str,
) -> Result<AttributeVerifier, OpenError> {
    let value_text = node.protocol_version().to_string();
    let value = AttributeValue::new(value_text.as_bytes()).map_err(|e| OpenError::InvalidName {
        what: "attribute value",
        name: value_text.clone(),
        reason: format!("{e:?}"),
    })?;
    AttributeVerifier::new()
        .require(&key(), &value)
        .map_err(|e| OpenError::Service {
            what: "service attributes",
            service: service.to_string(),
            reason: e.to_string(),
        })
}

/// Explains a failed open: a [`OpenError::VersionMismatch`] when the existing service
/// carries another protocol version, otherwise the generic [`OpenError::Service`].
pub(crate) fn open_failure(
    node: &Node,
    what: &'static str,
    service: &str,
    name: &ServiceName,
    pattern: MessagingPattern,
    reason: String,
) -> OpenError {
    if let Ok(Some(details)) = ipc::Service::details(name, node.iceoryx().config(), pattern) {
        let theirs = details
            .static_details
            .attributes()
            .key_value(&key(), 0)
            .map(|v| v.to_string())
            .unwrap_or_else(|| "none".to_string());
        if theirs != node.protocol_version().to_string() {
            return OpenError::VersionMismatch {
                service: service.to_string(),
                ours: node.protocol_version(),
                theirs,
            };
        }
    }
    OpenError::Service {
        what,
        service: service.to_string(),
        reason,
    }
}
