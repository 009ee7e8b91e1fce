//! The zenoh key expressions of one instance: `inchworm/<instance>/...`.
use crate::roles::Role;
use thiserror::Error;

/// First chunk of every key.
pub const ROOT: &str = "inchworm";

#[derive(Debug, Error, PartialEq, Eq)]
#[error("instance name `{instance}` cannot be a zenoh key chunk: it must be non-empty and free of `/ * $ ? #`")]
pub struct KeyError {
    pub instance: String,
}

/// The keys of one instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    pub fn new(instance: &str) -> Result<Keys, KeyError> {
        if instance.is_empty() || instance.contains(['/', '*', '$', '?', '#']) {
            return Err(KeyError {
                instance: instance.to_string(),
            });
        }
        Ok(Keys {
            prefix: format!("{ROOT}/{instance}"),
        })
    }

    /// The daemon's status, each new one and a heartbeat (gateway to ground).
    pub fn status(&self) -> String {
        format!("{}/status", self.prefix)
    }

    /// The daemon's events (gateway to ground).
    pub fn events(&self) -> String {
        format!("{}/events", self.prefix)
    }

    /// The queryable a console of `role` sends commands to. The access control lets a
    /// certificate query only its own role's key, so the role in the key is proven.
    pub fn command(&self, role: Role) -> String {
        format!("{}/command/{}", self.prefix, role.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_live_under_the_instance_and_wildcards_are_refused() {
        let keys = Keys::new("arm1").unwrap();
        assert_eq!(keys.status(), "inchworm/arm1/status");
        assert_eq!(keys.command(Role::Safety), "inchworm/arm1/command/safety");
        for bad in ["", "a/b", "*", "a$b", "x?", "#"] {
            assert!(Keys::new(bad).is_err(), "{bad}");
        }
    }
}
