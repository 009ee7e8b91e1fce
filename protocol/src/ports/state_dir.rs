//! The one folder where an instance's owners keep their locks and records
//! (armd's stance record, armd's and the backend's role locks).
//!
//! It belongs to whoever runs the process: `/run/inchworm` for root,
//! `$XDG_RUNTIME_DIR/inchworm` for anyone else (or `<temp dir>/inchworm-<uid>`
//! without one); `INCHWORM_STATE_DIR` overrides it. It is made 0700 and refused,
//! naming the owner, when it belongs to another user or is a symlink: a user
//! who made it first could otherwise plant symlinks that root writes through.
//! Files in it are opened with `O_NOFOLLOW`, and a record is written to a fresh
//! file (`create_new`) that is then renamed into place, so a reader sees the old
//! record or the new one, never half of one, and nothing is written through a
//! link.
use std::fs::{DirBuilder, File, OpenOptions};
use std::io::{Read, Write};
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// The variable that names another state folder (tests, a second set of instances).
pub const STATE_DIR_VARIABLE: &str = "INCHWORM_STATE_DIR";

/// Why the state folder or a file in it cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StateDirError {
    #[error("the state folder {path} is a symlink (to {target}): refused, it could point root's writes anywhere; remove it")]
    Symlink { path: String, target: String },
    #[error("the state folder {path} belongs to {owner} (uid {uid}), not to this user (uid {me}): refused; remove it or run as {owner}")]
    ForeignOwner {
        path: String,
        owner: String,
        uid: u32,
        me: u32,
    },
    #[error("the state folder {path} is not a folder")]
    NotAFolder { path: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

impl StateDirError {
    fn io(path: &Path, source: std::io::Error) -> StateDirError {
        StateDirError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// The state folder, checked: this user's own, 0700, not a link.
#[derive(Debug, Clone)]
pub struct StateDir {
    path: PathBuf,
}

/// Where this process's state folder is (not yet checked or made).
pub fn default_location() -> PathBuf {
    if let Some(dir) = std::env::var_os(STATE_DIR_VARIABLE) {
        return PathBuf::from(dir);
    }
    let uid = effective_uid();
    if uid == 0 {
        return PathBuf::from("/run/inchworm");
    }
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(runtime) if Path::new(&runtime).is_absolute() => Path::new(&runtime).join("inchworm"),
        _ => std::env::temp_dir().join(format!("inchworm-{uid}")),
    }
}

impl StateDir {
    /// This process's state folder ([`default_location`]), made if missing.
    pub fn open() -> Result<StateDir, StateDirError> {
        StateDir::open_at(&default_location())
    }

    /// The state folder at `path`, made 0700 if missing; refused if it is a link
    /// or another user's.
    pub fn open_at(path: &Path) -> Result<StateDir, StateDirError> {
        match DirBuilder::new().mode(0o700).create(path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(StateDirError::io(path, e)),
        }
        let meta = std::fs::symlink_metadata(path).map_err(|e| StateDirError::io(path, e))?;
        if meta.file_type().is_symlink() {
            return Err(StateDirError::Symlink {
                path: path.display().to_string(),
                target: std::fs::read_link(path)
                    .map_or_else(|_| "?".to_string(), |t| t.display().to_string()),
            });
        }
        if !meta.is_dir() {
            return Err(StateDirError::NotAFolder {
                path: path.display().to_string(),
            });
        }
        let me = effective_uid();
        if meta.uid() != me {
            return Err(StateDirError::ForeignOwner {
                path: path.display().to_string(),
                owner: user_name(meta.uid()),
                uid: meta.uid(),
                me,
            });
        }
        if meta.mode() & 0o077 != 0 {
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o700))
                .map_err(|e| StateDirError::io(path, e))?;
        }
        Ok(StateDir {
            path: path.to_path_buf(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `name` in the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Opens (creates, 0600) `name` for reading and writing without following a
    /// link and without truncating it: for a lock file.
    pub fn open_lock(&self, name: &str) -> Result<File, StateDirError> {
        let path = self.file(name);
        OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o600)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
            .map_err(|e| StateDirError::io(&path, e))
    }

    /// The text of `name`, or `None` if there is none; a link is an error (`ELOOP`).
    pub fn read(&self, name: &str) -> Result<Option<String>, StateDirError> {
        let path = self.file(name);
        let mut file = match OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
        {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(StateDirError::io(&path, e)),
        };
        let mut text = String::new();
        file.read_to_string(&mut text)
            .map_err(|e| StateDirError::io(&path, e))?;
        Ok(Some(text))
    }

    /// Replaces `name` with `bytes` ([`replace_file`]: a rename replaces a link
    /// itself, never what it points at).
    pub fn replace(&self, name: &str, bytes: &[u8]) -> Result<(), StateDirError> {
        let path = self.file(name);
        replace_file(&path, bytes).map_err(|e| StateDirError::io(&path, e))
    }
}

/// iceoryx2's folder and its owner's name, when it belongs to another user than
/// this process's: then the daemon's shared memory and sockets are not this user's
/// to open (iceoryx2 makes them 0600), and a link to the daemon cannot be made.
pub fn iceoryx2_files_of_another_user() -> Option<(PathBuf, String)> {
    let root = iceoryx2::config::Config::global_config().global.root_path();
    let path = PathBuf::from(root.to_string());
    let meta = std::fs::metadata(&path).ok()?;
    (meta.uid() != effective_uid()).then(|| (path, user_name(meta.uid())))
}

/// Replaces `path` with `bytes` so that `path` is only ever the old file or the
/// whole new one: written to a fresh file beside it (`create_new`, `O_NOFOLLOW`,
/// 0600), synced, then renamed over it. On a failure (a full disk) the fresh file
/// is removed and `path` is left as it was, never empty or cut short.
pub fn replace_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let aside = path.with_file_name(format!(".{name}.{}.new", std::process::id()));
    let _ = std::fs::remove_file(&aside);
    let written = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&aside)
        .and_then(|mut f| f.write_all(bytes).and_then(|_| f.sync_all()))
        .and_then(|_| std::fs::rename(&aside, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&aside);
    }
    written
}

fn effective_uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The login name of `uid`, or `uid N` when it has none.
pub fn user_name(uid: u32) -> String {
    let mut buf = vec![0 as libc::c_char; 4096];
    // SAFETY: a zeroed passwd is a valid out-parameter for getpwuid_r.
    let mut pwd: libc::passwd = unsafe { std::mem::zeroed() };
    let mut found: *mut libc::passwd = std::ptr::null_mut();
    // SAFETY: every pointer is to a live local of the size given.
    let rc = unsafe { libc::getpwuid_r(uid, &mut pwd, buf.as_mut_ptr(), buf.len(), &mut found) };
    if rc != 0 || found.is_null() || pwd.pw_name.is_null() {
        return format!("uid {uid}");
    }
    // SAFETY: getpwuid_r succeeded, so pw_name is a NUL-terminated string in `buf`.
    unsafe { std::ffi::CStr::from_ptr(pwd.pw_name) }
        .to_string_lossy()
        .into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fresh_folder_is_made_0700_and_records_are_replaced_whole() {
        let parent = tempfile::tempdir().unwrap();
        let path = parent.path().join("state");
        let dir = StateDir::open_at(&path).unwrap();
        let mode = std::fs::metadata(&path).unwrap().mode() & 0o777;
        assert_eq!(mode, 0o700);
        assert_eq!(dir.read("r").unwrap(), None);
        dir.replace("r", b"one").unwrap();
        dir.replace("r", b"two").unwrap();
        assert_eq!(dir.read("r").unwrap().as_deref(), Some("two"));
        let left: Vec<_> = std::fs::read_dir(&path).unwrap().collect();
        assert_eq!(left.len(), 1, "no aside file is left: {left:?}");
    }

    #[test]
    fn a_planted_link_in_the_folder_is_never_written_through() {
        let parent = tempfile::tempdir().unwrap();
        let dir = StateDir::open_at(&parent.path().join("state")).unwrap();
        let victim = parent.path().join("victim");
        std::fs::write(&victim, "precious").unwrap();
        std::os::unix::fs::symlink(&victim, dir.file("x.lock")).unwrap();
        std::os::unix::fs::symlink(&victim, dir.file("x.record")).unwrap();
        let lock = dir.open_lock("x.lock").unwrap_err();
        assert!(lock.to_string().contains("x.lock"), "{lock}");
        assert!(dir.read("x.record").is_err(), "a link read as a record");
        dir.replace("x.record", b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        assert!(!std::fs::symlink_metadata(dir.file("x.record"))
            .unwrap()
            .file_type()
            .is_symlink());
    }

    #[test]
    fn a_folder_that_is_a_link_is_refused_naming_it() {
        let parent = tempfile::tempdir().unwrap();
        let real = parent.path().join("real");
        std::fs::create_dir(&real).unwrap();
        let link = parent.path().join("state");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let e = StateDir::open_at(&link).unwrap_err();
        assert!(matches!(e, StateDirError::Symlink { .. }), "{e}");
        assert!(e.to_string().contains("symlink"), "{e}");
    }
}
