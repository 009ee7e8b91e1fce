//! Opening an Inchworm event service: the same settings and version check everywhere.
use iceoryx2::prelude::{ipc, MessagingPattern};
use iceoryx2::service::port_factory::event::PortFactory;

use crate::error::OpenError;
use crate::ports::node::{service_name, Node};
use crate::ports::protocol_attribute::{open_failure, version_requirement};

/// Largest event id any Inchworm event service carries (room above the
/// [`DaemonEvent`](crate::DaemonEvent) ids for later additions).
pub const EVENT_ID_MAX: usize = 15;

/// Opens (or creates) the event service `service` with Inchworm's settings.
pub(crate) fn open_event_service(
    node: &Node,
    service: &str,
) -> Result<PortFactory<ipc::Service>, OpenError> {
    let name = service_name(service)?;
    let requirement = version_requirement(node, service)?;
    node.iceoryx()
        .service_builder(&name)
        .event()
        .event_id_max_value(EVENT_ID_MAX)
        .open_or_create_with_attributes(&requirement)
        .map_err(|e| {
            open_failure(
                node,
                "event service",
                service,
                &name,
                MessagingPattern::Event,
                e.to_string(),
            )
        })
}
