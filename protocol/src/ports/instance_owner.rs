//! One daemon and one backend per instance.
//!
//! A process that commands, publishes or writes for an instance first claims its role:
//! an exclusive `flock` on `<instance>.<role>.lock` in the state folder ([`StateDir`]:
//! this user's own, never through a link), which holds the
//! owner's pid and program name for the message a second claimant gets. The kernel drops
//! the lock when the owner exits in any way (`kill -9` included), so a crashed owner
//! never blocks a new one; the stale file is simply taken over.
use super::state_dir::{StateDir, StateDirError};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::os::fd::AsRawFd;
use std::path::PathBuf;

/// The roles that have one owner per instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The control daemon (armd).
    Daemon,
    /// The backend behind the setpoints (armsim, armhw).
    Backend,
}

impl Role {
    /// The role's word in file names and messages.
    pub fn name(self) -> &'static str {
        match self {
            Role::Daemon => "daemon",
            Role::Backend => "backend",
        }
    }
}

/// Why a role could not be claimed.
#[derive(Debug, thiserror::Error)]
pub enum OwnerError {
    /// Another live process holds the role.
    #[error("another {role} already serves instance `{instance}`: {holder} holds {path}")]
    Held {
        /// The role's word.
        role: &'static str,
        /// The instance.
        instance: String,
        /// Who holds it, as the lock file says (`pid 1234 (armd)`).
        holder: String,
        /// The lock file.
        path: String,
    },
    /// The state folder is refused (a link, another user's).
    #[error("cannot claim the {role} of instance `{instance}`: {source}")]
    StateDir {
        /// The role's word.
        role: &'static str,
        /// The instance.
        instance: String,
        /// Why the folder or the lock file is refused.
        source: StateDirError,
    },
    /// The lock file could not be locked or written.
    #[error("cannot claim the {role} of instance `{instance}` at {path}: {source}")]
    Io {
        /// The role's word.
        role: &'static str,
        /// The instance.
        instance: String,
        /// The lock file.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
}

/// A held claim; the role is released when this is dropped (or the process ends).
#[derive(Debug)]
pub struct InstanceOwner {
    _file: File,
    path: PathBuf,
}

impl InstanceOwner {
    /// Claims `role` of `instance` for this process, or says who holds it.
    pub fn claim(instance: &str, role: Role) -> Result<InstanceOwner, OwnerError> {
        let refused = |source: StateDirError| OwnerError::StateDir {
            role: role.name(),
            instance: instance.to_string(),
            source,
        };
        let dir = StateDir::open().map_err(refused)?;
        let name = format!("{instance}.{}.lock", role.name());
        let path = dir.file(&name);
        let io = |source: std::io::Error| OwnerError::Io {
            role: role.name(),
            instance: instance.to_string(),
            path: path.display().to_string(),
            source,
        };
        let mut file = dir.open_lock(&name).map_err(refused)?;
        // SAFETY: flock on a file descriptor we own; no memory is involved.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            let error = std::io::Error::last_os_error();
            if error.raw_os_error() == Some(libc::EWOULDBLOCK) {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(OwnerError::Held {
                    role: role.name(),
                    instance: instance.to_string(),
                    holder: if holder.is_empty() {
                        "an unnamed process".to_string()
                    } else {
                        holder.to_string()
                    },
                    path: path.display().to_string(),
                });
            }
            return Err(io(error));
        }
        let program = std::env::args()
            .next()
            .and_then(|p| {
                std::path::Path::new(&p)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
            })
            .unwrap_or_else(|| "unknown".to_string());
        file.set_len(0).map_err(io)?;
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        write!(file, "pid {} ({program})", std::process::id()).map_err(io)?;
        file.flush().map_err(io)?;
        Ok(InstanceOwner { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instance(test: &str) -> String {
        format!("owner-{}-{test}", std::process::id())
    }

    #[test]
    fn a_second_claim_of_a_held_role_names_the_holder() {
        let instance = instance("second");
        let first = InstanceOwner::claim(&instance, Role::Daemon).expect("first claim");
        match InstanceOwner::claim(&instance, Role::Daemon) {
            Err(error @ OwnerError::Held { .. }) => {
                let text = error.to_string();
                assert!(text.contains(&instance), "{text}");
                assert!(
                    text.contains(&format!("pid {}", std::process::id())),
                    "{text}"
                );
            }
            other => panic!("expected Held, got {other:?}"),
        }
        drop(first);
    }

    #[test]
    fn roles_are_claimed_independently_and_released_on_drop() {
        let instance = instance("roles");
        let daemon = InstanceOwner::claim(&instance, Role::Daemon).expect("daemon");
        let backend = InstanceOwner::claim(&instance, Role::Backend).expect("backend");
        drop(daemon);
        let again = InstanceOwner::claim(&instance, Role::Daemon).expect("released on drop");
        drop((again, backend));
    }
}
