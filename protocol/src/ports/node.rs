//! One iceoryx2 node per process (or thread) and instance: where every port is opened.
use iceoryx2::node::NodeBuilder;
use iceoryx2::prelude::{ipc, NodeName, ServiceName, SignalHandlingMode};

use crate::error::OpenError;
use crate::services::ServiceNames;
use crate::PROTOCOL_VERSION;

/// The iceoryx2 node of one process (or thread) for one instance.
///
/// Every port constructor takes `&Node`: the node fixes the instance, so all service names
/// come from [`ServiceNames`] of that instance and two instances never see each other.
///
/// The node is `Send` (it can be created on one thread and moved to another), but the ports
/// opened from it are not: iceoryx2's `ipc::Service` ports are `!Send`, so open a port on
/// the thread that uses it.
///
/// iceoryx2's own SIGINT/SIGTERM handling is disabled: the binaries install their own
/// (`ctrlc`), and a library must not take the process's signals.
#[derive(Debug)]
pub struct Node {
    inner: iceoryx2::node::Node<ipc::Service>,
    names: ServiceNames,
    protocol_version: u32,
}

impl Node {
    /// Opens a node for `instance` speaking this crate's [`PROTOCOL_VERSION`].
    pub fn open(instance: &str) -> Result<Node, OpenError> {
        Node::build(instance, None, PROTOCOL_VERSION)
    }

    /// Opens a node for `instance` that shows up as `node_name` in iceoryx2's tools
    /// (`iox2 node list`), e.g. `armd`.
    pub fn open_named(instance: &str, node_name: &str) -> Result<Node, OpenError> {
        Node::build(instance, Some(node_name), PROTOCOL_VERSION)
    }

    /// Opens a node that claims protocol version `version` instead of [`PROTOCOL_VERSION`].
    ///
    /// Only for tests that play a peer of another version; a real program uses
    /// [`Node::open`].
    pub fn open_as_protocol_version(instance: &str, version: u32) -> Result<Node, OpenError> {
        Node::build(instance, None, version)
    }

    fn build(
        instance: &str,
        node_name: Option<&str>,
        protocol_version: u32,
    ) -> Result<Node, OpenError> {
        let names = ServiceNames::new(instance);
        // Every service name of the instance has this prefix; refuse a bad instance early.
        service_name(&names.commands())?;
        let mut builder = NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled);
        if let Some(name) = node_name {
            let name = NodeName::new(name).map_err(|e| OpenError::InvalidName {
                what: "node",
                name: name.to_string(),
                reason: format!("{e:?}"),
            })?;
            builder = builder.name(&name);
        }
        let inner = builder
            .create::<ipc::Service>()
            .map_err(|e| OpenError::Node {
                instance: instance.to_string(),
                reason: e.to_string(),
            })?;
        Ok(Node {
            inner,
            names,
            protocol_version,
        })
    }

    /// The instance this node serves.
    pub fn instance(&self) -> &str {
        &self.names.instance
    }

    /// The service names of this node's instance.
    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    /// The protocol version this node defines on services it creates and requires on
    /// services it opens.
    pub fn protocol_version(&self) -> u32 {
        self.protocol_version
    }

    pub(crate) fn iceoryx(&self) -> &iceoryx2::node::Node<ipc::Service> {
        &self.inner
    }
}

/// Turns a service name string into iceoryx2's type, with a readable error.
pub(crate) fn service_name(name: &str) -> Result<ServiceName, OpenError> {
    ServiceName::new(name).map_err(|e| OpenError::InvalidName {
        what: "service",
        name: name.to_string(),
        reason: format!("{e:?}"),
    })
}
