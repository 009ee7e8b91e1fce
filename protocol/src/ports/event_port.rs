//! The daemon's event service: goal finished, latched, unlatched, fault, status updated.
use std::cell::Cell;
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::{ipc, EventActivation, EventId};

use crate::error::{NotifyError, OpenError, WaitError};
use crate::events::DaemonEvent;
use crate::ports::event_service::{open_event_service, EVENT_ID_MAX};
use crate::ports::node::Node;
use crate::ports::wait_timeout::listener_timeout;

/// Signals [`DaemonEvent`]s on the instance's events service.
///
/// Not `Send`: create it on the thread that signals. [`notify`](Self::notify) is real-time
/// safe (no allocation, no lock, no I/O besides waking the listeners).
#[derive(Debug)]
pub struct EventNotifier {
    notifier: Notifier<ipc::Service>,
    service: Arc<str>,
}

impl EventNotifier {
    /// Opens (or creates) the instance's events service and a notifier on it.
    pub fn open(node: &Node) -> Result<EventNotifier, OpenError> {
        let service = node.names().events();
        let factory = open_event_service(node, &service)?;
        let notifier = factory
            .notifier_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "notifier",
                service: service.clone(),
                reason: e.to_string(),
            })?;
        Ok(EventNotifier {
            notifier,
            service: Arc::from(service.as_str()),
        })
    }

    /// Signals `event` to every listener. Real-time safe.
    pub fn notify(&self, event: DaemonEvent) -> Result<(), NotifyError> {
        self.notifier
            .notify_with_custom_event_id(EventId::new(event.id()))
            .map(|_| ())
            .map_err(|reason| NotifyError::Notify {
                service: self.service.clone(),
                reason,
            })
    }
}

/// Receives [`DaemonEvent`]s from the instance's events service.
///
/// iceoryx2 0.10 hands a listener its events as a set of (id, count) activations; this
/// listener keeps them in a fixed table and hands them out one at a time, lowest id
/// first, once per activation. The order between different events is not kept.
///
/// Not `Send`: create it on the thread that listens. No call allocates.
#[derive(Debug)]
pub struct EventListener {
    listener: Listener<ipc::Service>,
    pending: Cell<[u64; EVENT_ID_MAX + 1]>,
    service: Arc<str>,
}

impl EventListener {
    /// Opens (or creates) the instance's events service and a listener on it.
    pub fn open(node: &Node) -> Result<EventListener, OpenError> {
        let service = node.names().events();
        let factory = open_event_service(node, &service)?;
        let listener = factory
            .listener_builder()
            .create()
            .map_err(|e| OpenError::Port {
                what: "listener",
                service: service.clone(),
                reason: e.to_string(),
            })?;
        Ok(EventListener {
            listener,
            pending: Cell::new([0; EVENT_ID_MAX + 1]),
            service: Arc::from(service.as_str()),
        })
    }

    /// The next event that arrived, or `None` at once. Real-time safe.
    pub fn try_wait(&self) -> Result<Option<DaemonEvent>, WaitError> {
        if let Some(event) = self.take_pending() {
            return Ok(Some(event));
        }
        let mut pending = self.pending.get();
        let result = self
            .listener
            .try_wait(|activation| record(&mut pending, activation));
        self.pending.set(pending);
        self.check(result)?;
        Ok(self.take_pending())
    }

    /// The next event, sleeping up to `timeout` for one; `None` on timeout or when a
    /// signal interrupted the wait.
    pub fn timed_wait(&self, timeout: Duration) -> Result<Option<DaemonEvent>, WaitError> {
        if let Some(event) = self.take_pending() {
            return Ok(Some(event));
        }
        let Some(timeout) = listener_timeout(timeout) else {
            return self.try_wait();
        };
        let mut pending = self.pending.get();
        let result = self
            .listener
            .timed_wait(|activation| record(&mut pending, activation), timeout);
        self.pending.set(pending);
        self.check(result)?;
        Ok(self.take_pending())
    }

    fn check(&self, result: Result<u64, ListenerWaitError>) -> Result<(), WaitError> {
        match result {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(reason) => Err(WaitError::Listen {
                service: self.service.clone(),
                reason,
            }),
        }
    }

    fn take_pending(&self) -> Option<DaemonEvent> {
        let mut pending = self.pending.get();
        let mut found = None;
        for (id, count) in pending.iter_mut().enumerate() {
            if *count > 0 {
                *count -= 1;
                if let Some(event) = DaemonEvent::from_id(id) {
                    found = Some(event);
                    break;
                }
                // An id this version does not know: drop it.
                *count = 0;
            }
        }
        self.pending.set(pending);
        found
    }
}

fn record(pending: &mut [u64; EVENT_ID_MAX + 1], activation: EventActivation) {
    if let Some(slot) = pending.get_mut(activation.id.as_value()) {
        *slot = slot.saturating_add(activation.count.max(1));
    }
}
