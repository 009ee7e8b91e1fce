//! `armctl --connect`: the daemon on another host, through armgw over zenoh.
use crate::daemon_link::{LinkError, Transport};
use inchworm_gateway::zenoh_config::{check_locator, ConfigError};
use inchworm_gateway::{GroundLink, Security, TlsFiles};
use inchworm_protocol::{Command, CommandResponse, Status};
use std::path::Path;
use std::time::{Duration, Instant};

/// Where armgw is and how to reach it (the global `--connect`, `--tls-dir`, `--plaintext`).
#[derive(Debug, Clone)]
pub struct RemoteTarget {
    pub locator: String,
    pub security: Security,
}

/// Why the global `--connect` flags name no target armctl can use.
#[derive(Debug, thiserror::Error)]
pub enum TargetError {
    #[error(transparent)]
    Locator(ConfigError),
    #[error(
        "--connect {locator} needs --tls-dir DIR (with ca.pem, cert.pem, key.pem) or --plaintext"
    )]
    NoTlsDir { locator: String },
    #[error("--tls-dir: {0}")]
    Tls(ConfigError),
}

impl RemoteTarget {
    /// The target of `--connect LOCATOR` with `--tls-dir` or `--plaintext`; the locator's
    /// protocol must match (tls/, or tcp/ only with `--plaintext`).
    pub fn from_flags(
        locator: &str,
        tls_dir: Option<&Path>,
        plaintext: bool,
    ) -> Result<RemoteTarget, TargetError> {
        check_locator(locator, plaintext).map_err(TargetError::Locator)?;
        let security = if plaintext {
            eprintln!("armctl: WARNING: --plaintext: the link to {locator} is neither encrypted nor authenticated");
            Security::Plaintext
        } else {
            let dir = tls_dir.ok_or_else(|| TargetError::NoTlsDir {
                locator: locator.to_string(),
            })?;
            Security::Tls(TlsFiles::in_dir(dir).map_err(TargetError::Tls)?)
        };
        Ok(RemoteTarget {
            locator: locator.to_string(),
            security,
        })
    }
}

pub struct RemoteLink {
    instance: String,
    link: GroundLink,
    connected_at: Instant,
    /// The last status handed out, so that a heartbeat repeating it is not news.
    handed: Option<Status>,
}

impl RemoteLink {
    pub fn connect(instance: &str, target: &RemoteTarget) -> Result<RemoteLink, LinkError> {
        let link = GroundLink::connect(&target.locator, instance, &target.security)?;
        Ok(RemoteLink {
            instance: instance.to_string(),
            link,
            connected_at: Instant::now(),
            handed: None,
        })
    }
}

impl Transport for RemoteLink {
    fn instance(&self) -> &str {
        &self.instance
    }

    /// As armgw last said (the link has its first envelope once connected).
    fn daemon_present(&mut self) -> Result<bool, LinkError> {
        Ok(self.link.poll()?.is_some_and(|r| r.envelope.daemon_present))
    }

    fn call(&self, cmd: &Command, timeout: Duration) -> Result<CommandResponse, LinkError> {
        Ok(self.link.call(cmd, timeout)?)
    }

    fn newest(&mut self) -> Result<Option<Status>, LinkError> {
        let status = self.link.poll()?.and_then(|r| r.envelope.status);
        match status {
            Some(s) if self.handed != Some(s) => {
                self.handed = Some(s);
                Ok(Some(s))
            }
            _ => Ok(None),
        }
    }

    fn link_silence(&self) -> Option<Duration> {
        Some(
            self.link
                .newest()
                .map_or(self.connected_at.elapsed(), |r| r.received_at.elapsed()),
        )
    }

    fn status_age(&self) -> Option<Duration> {
        self.link
            .newest()
            .filter(|r| r.envelope.status.is_some())
            .map(|r| r.age())
    }

    fn locator(&self) -> Option<&str> {
        Some(self.link.locator())
    }
}
