//! Thin iceoryx2 port wrappers, so that every part opens the services the same way.
//!
//! Open one [`Node`] per process (or per thread) for an instance, then the typed ports
//! from it. Every service is opened with the protocol version attribute (see
//! [`PROTOCOL_VERSION_ATTRIBUTE`]), so a peer of another version gets
//! [`OpenError::VersionMismatch`](crate::OpenError::VersionMismatch) at connect.
//!
//! Real-time safe (no allocation, no lock, no I/O on the steady-state path, once the port
//! is open): [`TopicPublisher::notify`], [`TopicSubscriber::try_recv`],
//! [`TopicSubscriber::latest`], [`EventNotifier::notify`], [`EventListener::try_wait`].
//! The waiting calls do not allocate either, but they block.
//!
//! [`TopicPublisher::send`] (and `send_and_notify`) format nothing and lock nothing, but
//! make exactly one small heap allocation per sample inside iceoryx2 0.10 itself:
//! `Publisher::loan_uninit` boxes an `Rc` for the loaned sample, freed when it is sent.
//! No public iceoryx2 0.10 call avoids it (`send_copy` loans the same way).
//! `tests/allocation.rs` pins the count at one per send, so anything more fails a test. Opening ports, the command
//! server and the command client allocate and are not for a real-time loop.
mod command_port;
mod event_port;
mod event_service;
mod instance_owner;
mod node;
mod protocol_attribute;
mod state_dir;
mod topic;
mod wait_timeout;

pub use command_port::{
    goal_call_timeout, Answer, CommandClient, CommandServer, HeldRequest, CALL_TIMEOUT,
};
pub use event_port::{EventListener, EventNotifier};
pub use event_service::EVENT_ID_MAX;
pub use instance_owner::{InstanceOwner, OwnerError, Role};
pub use node::Node;
pub use protocol_attribute::PROTOCOL_VERSION_ATTRIBUTE;
pub use state_dir::{
    default_location, iceoryx2_files_of_another_user, replace_file, user_name, StateDir,
    StateDirError, STATE_DIR_VARIABLE,
};
pub use topic::{Topic, TopicPublisher, TopicSpec, TopicSubscriber};
pub use wait_timeout::listener_timeout;
