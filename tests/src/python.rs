//! The Python readers some tests check the project's files with (PyPI's
//! `mcap`, `mcap-ros2-support`, `rosbags`, `websockets`): a virtual environment
//! under `target/python-venv` that `tests/python/venv.sh` makes once (again only
//! when `tests/python/requirements.txt` changes), and the scripts beside it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;

/// Making the venv: pip fetches three packages and their dependencies from PyPI
/// (about 30 s on a quiet network); a stalled mirror fails the test here
/// instead of holding it.
const VENV_LIMIT: Duration = Duration::from_secs(600);

fn python_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("python")
}

/// `tests/python/SCRIPT`, for a test that runs a script as a child of its own.
pub fn script_path(script: &str) -> PathBuf {
    python_dir().join(script)
}

/// The venv's python, made if needed. Panics saying what failed (python3 or
/// pip missing, PyPI unreachable).
pub fn venv_python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| make_venv("requirements.txt", "python-venv"))
}

/// The DDS peer's venv (PyPI's `cyclonedds`, `requirements-dds.txt`), made
/// if needed into `target/python-venv-dds`, apart from the readers' venv.
pub fn dds_python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| make_venv("requirements-dds.txt", "python-venv-dds"))
}

/// `tests/python/venv.sh` for `requirements` (a file beside it) into `target/<dir>`.
fn make_venv(requirements: &str, dir: &str) -> PathBuf {
    let script = python_dir().join("venv.sh");
    let venv = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("target")
        .join(dir);
    let out = crate::run_command(
        Command::new("bash")
            .arg(&script)
            .env("INCHWORM_PYTHON_VENV", &venv)
            .env(
                "INCHWORM_PYTHON_REQUIREMENTS",
                python_dir().join(requirements),
            ),
        "tests/python/venv.sh",
        VENV_LIMIT,
    );
    assert!(
        out.status.success(),
        "tests/python/venv.sh failed (it needs python3 with venv and pip, and PyPI):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    PathBuf::from(String::from_utf8_lossy(&out.stdout).trim())
}

/// Runs `tests/python/SCRIPT ARGS...` with the venv's python; killed (and the
/// test failed) past `limit`.
pub fn run_script(script: &str, args: &[&str], limit: Duration) -> Output {
    run_with(venv_python(), script, args, limit)
}

/// Runs `tests/python/SCRIPT ARGS...` with the DDS peer's python ([`dds_python`]).
pub fn run_dds_script(script: &str, args: &[&str], limit: Duration) -> Output {
    run_with(dds_python(), script, args, limit)
}

/// Runs `tests/python/SCRIPT ARGS...` with the system's python3 (scripts that use the
/// standard library only, no venv); killed (and the test failed) past `limit`.
pub fn run_stdlib_script(script: &str, args: &[&str], limit: Duration) -> Output {
    run_with(Path::new("python3"), script, args, limit)
}

fn run_with(python: &Path, script: &str, args: &[&str], limit: Duration) -> Output {
    crate::run_command(
        Command::new(python)
            .arg(python_dir().join(script))
            .args(args),
        script,
        limit,
    )
}
