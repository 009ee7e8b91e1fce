//! Service names under a per-instance prefix.

/// The names of every service of one instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// The instance prefix (`--instance NAME`).
    pub instance: String,
}

impl ServiceNames {
    /// The names of instance `instance`.
    pub fn new(instance: &str) -> ServiceNames {
        ServiceNames {
            instance: instance.to_string(),
        }
    }
    /// Publish-subscribe: setpoints, daemon to backend.
    pub fn setpoints(&self) -> String {
        format!("{}/setpoints", self.instance)
    }
    /// Event service the daemon signals after publishing a setpoint.
    pub fn setpoint_events(&self) -> String {
        format!("{}/setpoints/ready", self.instance)
    }
    /// Publish-subscribe: feedback, backend to daemon.
    pub fn feedback(&self) -> String {
        format!("{}/feedback", self.instance)
    }
    /// Event service the backend signals after publishing feedback.
    pub fn feedback_events(&self) -> String {
        format!("{}/feedback/ready", self.instance)
    }
    /// Request-response: commands, client to daemon.
    pub fn commands(&self) -> String {
        format!("{}/commands", self.instance)
    }
    /// Event service a client signals after sending a command, so the daemon's command
    /// thread can sleep until a request arrives.
    pub fn command_events(&self) -> String {
        format!("{}/commands/ready", self.instance)
    }
    /// Publish-subscribe: status, daemon to clients.
    pub fn status(&self) -> String {
        format!("{}/status", self.instance)
    }
    /// Event service: [`DaemonEvent`](crate::DaemonEvent)s.
    pub fn events(&self) -> String {
        format!("{}/events", self.instance)
    }
}
