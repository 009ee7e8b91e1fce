//! Service names under a per-instance prefix.

/// The names of every service of one instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    pub instance: String,
}

impl ServiceNames {
    pub fn new(instance: &str) -> ServiceNames {
        ServiceNames {
            instance: instance.to_string(),
        }
    }
    pub fn setpoints(&self) -> String {
        format!("{}/setpoints", self.instance)
    }
    pub fn setpoint_events(&self) -> String {
        format!("{}/setpoints/ready", self.instance)
    }
    pub fn feedback(&self) -> String {
        format!("{}/feedback", self.instance)
    }
    pub fn feedback_events(&self) -> String {
        format!("{}/feedback/ready", self.instance)
    }
    pub fn commands(&self) -> String {
        format!("{}/commands", self.instance)
    }
    /// Event service a client signals after sending a command, so the daemon's command
    /// thread can sleep until a request arrives.
    pub fn command_events(&self) -> String {
        format!("{}/commands/ready", self.instance)
    }
    pub fn status(&self) -> String {
        format!("{}/status", self.instance)
    }
    pub fn events(&self) -> String {
        format!("{}/events", self.instance)
    }
}
