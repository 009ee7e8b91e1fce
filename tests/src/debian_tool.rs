//! A tool from a Debian package that a test drives (headless Chromium, `systemd-analyze`):
//! found on the PATH, or installed once with apt-get when the tests run as root (as on
//! the project's machines and in CI); otherwise the test fails, saying what to install.
use std::collections::HashMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Mutex;

fn on_path(program: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(program))
            .find(|p| p.is_file())
    })
}

/// Installs Debian's `package`, once per test process, if this runs as root.
fn install(program: &str, package: &str) -> Option<PathBuf> {
    static TRIED: Mutex<Option<HashMap<String, Option<PathBuf>>>> = Mutex::new(None);
    let mut tried = TRIED.lock().unwrap_or_else(|e| e.into_inner());
    let tried = tried.get_or_insert_with(HashMap::new);
    if let Some(found) = tried.get(package) {
        return found.clone();
    }
    // SAFETY: geteuid has no preconditions.
    let found = if unsafe { libc::geteuid() } != 0 {
        None
    } else {
        eprintln!("{program} not found: installing Debian's `{package}` package with apt-get");
        let apt = |args: &[&str]| {
            Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive")
                .stdin(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
        };
        let _ = apt(&["update", "-qq"]);
        apt(&["install", "-y", "-qq", package]);
        on_path(program)
    };
    tried.insert(package.to_string(), found.clone());
    found
}

/// `program` from Debian's `package`: on the PATH, else installed with apt-get when
/// running as root. `None` when neither gives it.
pub fn find_or_install(program: &str, package: &str) -> Option<PathBuf> {
    on_path(program).or_else(|| install(program, package))
}

/// [`find_or_install`], panicking with what to install.
pub fn debian_tool(program: &str, package: &str) -> PathBuf {
    find_or_install(program, package).unwrap_or_else(|| {
        panic!(
            "`{program}` is needed for this test and was not found: install Debian's \
             `{package}` package (apt-get install -y {package})"
        )
    })
}
