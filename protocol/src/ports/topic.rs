//! Typed publish-subscribe topics (setpoints, feedback, status), each optionally paired
//! with a "ready" event service so a receiver can sleep until a sample arrives.
use std::fmt::Debug;
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, MessagingPattern, ZeroCopySend};

use crate::error::{NotifyError, OpenError, ReceiveError, SendError, WaitError};
use crate::payload::{Feedback, Setpoint, Status};
use crate::ports::event_service::open_event_service;
use crate::ports::node::{service_name, Node};
use crate::ports::protocol_attribute::{open_failure, version_requirement};
use crate::ports::wait_timeout::listener_timeout;
use crate::services::ServiceNames;

/// How a topic is laid out: its service, its paired ready event, its queue sizes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSpec {
    /// The publish-subscribe service name.
    pub service: String,
    /// The paired event service a publisher signals after sending, if any.
    pub ready_event: Option<String>,
    /// Samples a subscriber receives when it connects (the newest ones).
    pub history: usize,
    /// Samples a subscriber buffers; when it is full the oldest is overwritten.
    pub buffer: usize,
    /// Most publishers on the topic.
    pub max_publishers: usize,
    /// Most subscribers on the topic.
    pub max_subscribers: usize,
}

impl TopicSpec {
    /// Setpoints, daemon to backend: a few samples of buffer, no history (a setpoint from
    /// before the backend connected is stale), paired with `setpoints/ready`.
    pub fn setpoints(names: &ServiceNames) -> TopicSpec {
        TopicSpec {
            service: names.setpoints(),
            ready_event: Some(names.setpoint_events()),
            history: 0,
            buffer: 4,
            max_publishers: 2,
            max_subscribers: 4,
        }
    }

    /// Feedback, backend to daemon: like setpoints, paired with `feedback/ready`.
    pub fn feedback(names: &ServiceNames) -> TopicSpec {
        TopicSpec {
            service: names.feedback(),
            ready_event: Some(names.feedback_events()),
            history: 0,
            buffer: 4,
            max_publishers: 2,
            max_subscribers: 4,
        }
    }

    /// Status, daemon to clients: history 1 so a client that connects gets the newest
    /// status at once; no paired event (clients poll, or listen for
    /// [`DaemonEvent::StatusUpdated`](crate::DaemonEvent::StatusUpdated)).
    pub fn status(names: &ServiceNames) -> TopicSpec {
        TopicSpec {
            service: names.status(),
            ready_event: None,
            history: 1,
            buffer: 2,
            max_publishers: 2,
            max_subscribers: 16,
        }
    }
}

/// A payload that travels on a topic of its own; picks the [`TopicSpec`] for
/// [`TopicPublisher::open`] and [`TopicSubscriber::open`].
pub trait Topic: Copy + ZeroCopySend + Debug + 'static {
    /// The topic of this payload in the given instance.
    fn spec(names: &ServiceNames) -> TopicSpec;
}

impl Topic for Setpoint {
    fn spec(names: &ServiceNames) -> TopicSpec {
        TopicSpec::setpoints(names)
    }
}

impl Topic for Feedback {
    fn spec(names: &ServiceNames) -> TopicSpec {
        TopicSpec::feedback(names)
    }
}

impl Topic for Status {
    fn spec(names: &ServiceNames) -> TopicSpec {
        TopicSpec::status(names)
    }
}

type PortFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;

fn open_topic<T: Copy + ZeroCopySend + Debug + 'static>(
    node: &Node,
    spec: &TopicSpec,
) -> Result<PortFactory<T>, OpenError> {
    let name = service_name(&spec.service)?;
    let requirement = version_requirement(node, &spec.service)?;
    node.iceoryx()
        .service_builder(&name)
        .publish_subscribe::<T>()
        .history_size(spec.history)
        .subscriber_max_buffer_size(spec.buffer)
        .enable_safe_overflow(true)
        .max_publishers(spec.max_publishers)
        .max_subscribers(spec.max_subscribers)
        .open_or_create_with_attributes(&requirement)
        .map_err(|e| {
            open_failure(
                node,
                "publish-subscribe service",
                &spec.service,
                &name,
                MessagingPattern::PublishSubscribe,
                e.to_string(),
            )
        })
}

/// Sends samples of `T` on a topic.
///
/// Not `Send`: create it on the thread that publishes. [`notify`](Self::notify) is
/// real-time safe (no allocation, no lock, no I/O). [`send`](Self::send) locks nothing and
/// formats nothing, but iceoryx2 0.10 allocates one small `Rc` per loaned sample (see
/// [`ports`](crate::ports)).
#[derive(Debug)]
pub struct TopicPublisher<T: Copy + ZeroCopySend + Debug + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Option<Notifier<ipc::Service>>,
    service: Arc<str>,
    ready_service: Arc<str>,
}

impl<T: Topic> TopicPublisher<T> {
    /// Opens (or creates) the topic of `T` in the node's instance.
    pub fn open(node: &Node) -> Result<Self, OpenError> {
        Self::open_with(node, &T::spec(node.names()))
    }
}

impl<T: Copy + ZeroCopySend + Debug + 'static> TopicPublisher<T> {
    /// Opens (or creates) the topic `spec` describes, with its paired ready event if any.
    pub fn open_with(node: &Node, spec: &TopicSpec) -> Result<Self, OpenError> {
        let factory = open_topic::<T>(node, spec)?;
        let publisher = factory
            .publisher_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "publisher",
                service: spec.service.clone(),
                reason: e.to_string(),
            })?;
        let notifier = match &spec.ready_event {
            Some(event) => {
                let events = open_event_service(node, event)?;
                Some(
                    events
                        .notifier_builder()
                        .create()
                        .map_err(|e| OpenError::Port {
                            what: "notifier",
                            service: event.clone(),
                            reason: e.to_string(),
                        })?,
                )
            }
            None => None,
        };
        Ok(TopicPublisher {
            publisher,
            notifier,
            service: Arc::from(spec.service.as_str()),
            ready_service: Arc::from(spec.ready_event.as_deref().unwrap_or("")),
        })
    }

    /// Publishes one sample: loans shared memory, writes `value` into it, delivers it to
    /// every connected subscriber. No lock, no formatting; one small allocation inside
    /// iceoryx2 0.10 per sample.
    pub fn send(&self, value: &T) -> Result<(), SendError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|reason| SendError::Loan {
                service: self.service.clone(),
                reason,
            })?;
        sample
            .write_payload(*value)
            .send()
            .map_err(|reason| SendError::Deliver {
                service: self.service.clone(),
                reason,
            })?;
        Ok(())
    }

    /// Wakes subscribers waiting in [`TopicSubscriber::wait`]. Does nothing on a topic
    /// without a paired ready event. Real-time safe.
    pub fn notify(&self) -> Result<(), NotifyError> {
        match &self.notifier {
            Some(notifier) => notifier
                .notify()
                .map(|_| ())
                .map_err(|reason| NotifyError::Notify {
                    service: self.ready_service.clone(),
                    reason,
                }),
            None => Ok(()),
        }
    }

    /// [`send`](Self::send), then [`notify`](Self::notify).
    pub fn send_and_notify(&self, value: &T) -> Result<(), SendError> {
        self.send(value)?;
        // A failed wake-up is not a failed send: the sample is delivered and a polling
        // subscriber sees it; a waiting one sees it at its next wake.
        let _ = self.notify();
        Ok(())
    }

    /// The publish-subscribe service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// Receives samples of `T` from a topic, by busy polling ([`try_recv`](Self::try_recv),
/// [`latest`](Self::latest)) or by sleeping until one arrives ([`wait`](Self::wait)).
///
/// Not `Send`: create it on the thread that receives. `try_recv`, `latest` and the `wait`
/// calls do not allocate; `wait` blocks (up to its timeout), so it belongs on a thread that
/// may sleep, such as a backend's loop.
#[derive(Debug)]
pub struct TopicSubscriber<T: Copy + ZeroCopySend + Debug + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Option<Listener<ipc::Service>>,
    service: Arc<str>,
    ready_service: Arc<str>,
}

/// How long [`TopicSubscriber::wait`] sleeps between polls on a topic without a ready event.
const POLL_STEP: Duration = Duration::from_millis(1);

impl<T: Topic> TopicSubscriber<T> {
    /// Opens (or creates) the topic of `T` in the node's instance.
    pub fn open(node: &Node) -> Result<Self, OpenError> {
        Self::open_with(node, &T::spec(node.names()))
    }
}

impl<T: Copy + ZeroCopySend + Debug + 'static> TopicSubscriber<T> {
    /// Opens (or creates) the topic `spec` describes, with its paired ready event if any.
    pub fn open_with(node: &Node, spec: &TopicSpec) -> Result<Self, OpenError> {
        let factory = open_topic::<T>(node, spec)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(spec.buffer)
            .create()
            .map_err(|e| OpenError::Port {
                what: "subscriber",
                service: spec.service.clone(),
                reason: e.to_string(),
            })?;
        let listener = match &spec.ready_event {
            Some(event) => {
                let events = open_event_service(node, event)?;
                Some(
                    events
                        .listener_builder()
                        .create()
                        .map_err(|e| OpenError::Port {
                            what: "listener",
                            service: event.clone(),
                            reason: e.to_string(),
                        })?,
                )
            }
            None => None,
        };
        Ok(TopicSubscriber {
            subscriber,
            listener,
            service: Arc::from(spec.service.as_str()),
            ready_service: Arc::from(spec.ready_event.as_deref().unwrap_or("")),
        })
    }

    /// Takes the oldest buffered sample, copied out, or `None`. Real-time safe.
    pub fn try_recv(&self) -> Result<Option<T>, ReceiveError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(reason) => Err(ReceiveError::Receive {
                service: self.service.clone(),
                reason,
            }),
        }
    }

    /// Drains the buffer and returns the newest sample, or `None` if nothing arrived.
    /// Real-time safe.
    pub fn latest(&self) -> Result<Option<T>, ReceiveError> {
        let mut newest = None;
        while let Some(value) = self.try_recv()? {
            newest = Some(value);
        }
        Ok(newest)
    }

    /// Sleeps until a sample arrives or `timeout` passes; returns the oldest buffered
    /// sample, or `None` on timeout (or when a signal interrupted the wait, so a caller
    /// can check its shutdown flag). Sleeps on the paired ready event; a topic without
    /// one is polled every millisecond. No allocation.
    pub fn wait(&self, timeout: Duration) -> Result<Option<T>, WaitError> {
        self.wait_for(timeout, Self::try_recv)
    }

    /// Like [`wait`](Self::wait), but drains the buffer and returns the newest sample.
    pub fn wait_latest(&self, timeout: Duration) -> Result<Option<T>, WaitError> {
        self.wait_for(timeout, Self::latest)
    }

    fn wait_for(
        &self,
        timeout: Duration,
        take: impl Fn(&Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, WaitError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(value) = take(self)? {
                return Ok(Some(value));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let remaining = deadline - now;
            // `remaining` is positive here; rounded up so that iceoryx2 never reads it as forever.
            let timeout = listener_timeout(remaining).unwrap_or(POLL_STEP);
            match &self.listener {
                Some(listener) => match listener.timed_wait(|_| (), timeout) {
                    Ok(_) => {}
                    Err(ListenerWaitError::InterruptSignal) => {
                        return take(self).map_err(WaitError::from)
                    }
                    Err(reason) => {
                        return Err(WaitError::Listen {
                            service: self.ready_service.clone(),
                            reason,
                        })
                    }
                },
                None => std::thread::sleep(remaining.min(POLL_STEP)),
            }
        }
    }

    /// The descriptor that turns readable when a publisher notifies the paired ready event,
    /// for a caller that waits on it together with a clock of its own (`ppoll` with a
    /// nanosecond timeout, where iceoryx2's own timed waits round to the kernel tick or to
    /// a millisecond); `None` on a topic without a ready event. Valid while `self` lives.
    pub fn ready_descriptor(&self) -> Option<std::os::fd::RawFd> {
        use iceoryx2::prelude::FileDescriptorBased;
        // SAFETY: the handle is only read; the listener keeps the descriptor open as long
        // as `self`, and callers only poll it.
        self.listener
            .as_ref()
            .map(|listener| unsafe { listener.file_descriptor().native_handle() })
    }

    /// Takes the ready event's pending wake-ups without blocking, so that
    /// [`ready_descriptor`](Self::ready_descriptor) stays quiet until the next notify.
    /// No allocation; does nothing on a topic without a ready event.
    pub fn clear_ready(&self) -> Result<(), WaitError> {
        match &self.listener {
            Some(listener) => match listener.try_wait(|_| ()) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
                Err(reason) => Err(WaitError::Listen {
                    service: self.ready_service.clone(),
                    reason,
                }),
            },
            None => Ok(()),
        }
    }

    /// Whether [`wait`](Self::wait) sleeps on a paired ready event (`true`) or polls.
    pub fn has_ready_event(&self) -> bool {
        self.listener.is_some()
    }

    /// The publish-subscribe service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}
