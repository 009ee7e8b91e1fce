//! Shared pieces of the end-to-end tests: locating (building) the real
//! binaries, unique instance names, running processes with deadlines, and
//! reading telemetry.
pub mod chromium;
pub mod debian_tool;
pub mod estop;
pub mod fault_checks;
pub mod ground;
pub mod live_view;
pub mod python;
pub mod scripted_backend;
pub mod walk;
pub mod walk_invariants;

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::OnceLock;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

fn workspace_manifest() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("Cargo.toml")
}

/// The folder `cargo test` put this test's binaries in (`target/debug`).
fn profile_dir() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    Some(exe.parent()?.parent()?.to_path_buf())
}

/// Newest modification time of the sources a binary can be built from: every
/// `.rs`, `.toml`, `.lock`, `.html`, `.js` and `.css` file of the workspace
/// outside `target`, `out`, dot folders and the test, bench and example folders.
fn newest_source(dir: &Path) -> std::time::SystemTime {
    let mut newest = std::time::SystemTime::UNIX_EPOCH;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return newest;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let Ok(meta) = entry.metadata() else { continue };
        if meta.is_dir() {
            // Run records (`out/`, walk.html among them) are written while tests run.
            let skipped = ["target", "tests", "benches", "examples", "out"];
            if !skipped.contains(&name.as_ref()) && !name.starts_with('.') {
                newest = newest.max(newest_source(&path));
            }
        } else if matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("rs" | "toml" | "lock" | "html" | "js" | "css")
        ) {
            newest = newest.max(meta.modified().unwrap_or(newest));
        }
    }
    newest
}

/// The binary `cargo test --workspace` built beside this test, if it is newer
/// than every source. Using it (rather than building again) matters: a
/// `cargo build -p` resolves features per package, so it would compile a
/// second and third copy of the dependency tree, gigabytes on a small CI disk.
fn prebuilt(bin: &str) -> Option<PathBuf> {
    let path = profile_dir()?.join(bin);
    let built = std::fs::metadata(&path).ok()?.modified().ok()?;
    let workspace = workspace_manifest().parent()?.to_path_buf();
    (built >= newest_source(&workspace)).then_some(path)
}

/// The test target this process is (`mcap_recording` for
/// `target/debug/deps/mcap_recording-<hash>`), when it is an integration test of
/// this package.
fn this_test_target() -> Option<String> {
    let exe = std::env::current_exe().ok()?;
    let stem = exe.file_stem()?.to_str()?;
    let (name, _hash) = stem.rsplit_once('-')?;
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(format!("{name}.rs"));
    file.exists().then(|| name.to_string())
}

/// The binary `bin`: the one `cargo test --workspace` built if it is current,
/// else built now (as when one test file runs after a source changed).
///
/// It is built as the workspace's test run builds it: `--workspace` with a test
/// target (this one), so that features resolve over every member with the
/// dev-dependencies, as for the test itself. `cargo build -p PACKAGE` resolved
/// them for that package alone and compiled a second copy of the whole
/// dependency tree (iceoryx2, rapier, zstd ...): ten minutes and more on a
/// loaded machine, which is why the recording test once never finished.
pub(crate) fn build(bin: &str) -> PathBuf {
    if let Some(path) = prebuilt(bin) {
        return path;
    }
    eprintln!("{bin}: no current build beside the tests, building it (cargo build --workspace)");
    let dev_target = match this_test_target() {
        Some(name) => vec!["--test".to_string(), name],
        None => vec!["--tests".to_string()],
    };
    let messages = escargot::CargoBuild::new()
        .manifest_path(workspace_manifest())
        .arg("--workspace")
        .args(dev_target)
        .bin(bin)
        .current_release()
        .exec()
        .unwrap_or_else(|e| panic!("building {bin}: {e}"));
    // Read to the end: a failed build is an error after the last message. The
    // binary is where the workspace build puts it (a test target of the same
    // name in another package may build that package's binaries too).
    for message in messages {
        message.unwrap_or_else(|e| panic!("building {bin}: {e}"));
    }
    let path = profile_dir().expect("the test binary's folder").join(bin);
    assert!(path.exists(), "cargo built no {}", path.display());
    path
}

/// Path of `armd`, built on first use.
pub fn armd() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armd"))
}

/// Path of `armsim`, built on first use.
pub fn armsim() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armsim"))
}

/// Path of `armhw` (the hardware-driver stub), built on first use.
pub fn armhw() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armhw"))
}

/// Path of `armctl`, built on first use.
pub fn armctl() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armctl"))
}

/// Path of `armros2` (the ROS 2 bridge), built on first use.
pub fn armros2() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armros2"))
}

/// An instance name no other test or run uses.
pub fn unique_instance(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

/// A child process killed when dropped (so a failing test leaves nothing behind).
pub struct Running {
    pub child: Option<Child>,
    pub name: String,
}

impl Running {
    pub fn spawn(name: &str, program: &Path, args: &[&str]) -> Running {
        let mut command = Command::new(program);
        command.args(args);
        Running::spawn_command(name, &mut command)
    }

    /// Starts `command` (stdin closed, stdout and stderr piped).
    pub fn spawn_command(name: &str, command: &mut Command) -> Running {
        let child = command
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        Running {
            child: Some(child),
            name: name.to_string(),
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.as_ref().expect("running").id() as i32
    }

    /// Whether the process has ended (it is not reaped of its output: see
    /// [`Running::wait_with_output`]).
    pub fn has_exited(&mut self) -> bool {
        let child = self.child.as_mut().expect("running");
        matches!(child.try_wait(), Ok(Some(_)))
    }

    /// Sends a signal (SIGTERM, SIGINT).
    pub fn signal(&self, signal: i32) {
        // SAFETY: kill on our own child's pid.
        unsafe { libc::kill(self.pid(), signal) };
    }

    /// Waits up to `limit` for the exit; kills on overrun and panics. Both
    /// pipes are read while the child runs, so a child that writes more than a
    /// pipe holds (64 KiB) is not held up until the limit.
    pub fn wait_with_output(mut self, limit: Duration) -> (ExitStatus, String, String) {
        let mut child = self.child.take().expect("running");
        fn drain(pipe: Option<impl Read + Send + 'static>) -> JoinHandle<String> {
            std::thread::spawn(move || {
                let mut bytes = Vec::new();
                if let Some(mut pipe) = pipe {
                    let _ = pipe.read_to_end(&mut bytes);
                }
                String::from_utf8_lossy(&bytes).into_owned()
            })
        }
        let (stdout, stderr) = (drain(child.stdout.take()), drain(child.stderr.take()));
        let start = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().expect("try_wait") {
                break Some(status);
            }
            if start.elapsed() > limit {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let stdout = stdout.join().expect("stdout reader");
        let stderr = stderr.join().expect("stderr reader");
        match status {
            Some(status) => (status, stdout, stderr),
            None => panic!(
                "{} did not exit within {limit:?}\nstdout:\n{stdout}\nstderr:\n{stderr}",
                self.name
            ),
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Runs a command to completion within `limit`.
pub fn run(program: &Path, args: &[&str], limit: Duration) -> Output {
    let mut command = Command::new(program);
    command.args(args);
    run_command(&mut command, &program.display().to_string(), limit)
}

/// Runs `command` (named `name` in a failure) to completion within `limit`.
pub fn run_command(command: &mut Command, name: &str, limit: Duration) -> Output {
    let r = Running::spawn_command(name, command);
    let (status, stdout, stderr) = r.wait_with_output(limit);
    Output {
        status,
        stdout: stdout.into_bytes(),
        stderr: stderr.into_bytes(),
    }
}

/// Asserts that the process of `out` exited 0; else fails saying `what`, then its
/// stdout and stderr.
pub fn assert_succeeded(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}\n{}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Polls `armctl status --json` until the daemon answers.
pub fn wait_for_daemon(instance: &str, limit: Duration) -> serde_json::Value {
    let start = Instant::now();
    loop {
        let out = run(
            armctl(),
            &["status", "--json", "--instance", instance],
            Duration::from_secs(20),
        );
        // armd answers while it waits for its backend; it is up once its loop runs.
        let status: Option<serde_json::Value> = out
            .status
            .success()
            .then(|| serde_json::from_slice(&out.stdout).expect("status JSON"));
        match &status {
            Some(s) if s["phase"] != "waiting-for-backend" => return s.clone(),
            _ => {}
        }
        if start.elapsed() > limit {
            panic!(
                "daemon on {instance} did not come up (its loop running): {}{}",
                text(&out.stderr),
                status.map_or(String::new(), |s| s.to_string())
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// One `armctl demo --json` run into a fresh folder: its exit, its report, the folder given
/// as `--out`, and the run folder the demo made under it (the report's `out_dir`).
pub struct DemoRun {
    pub out: Output,
    pub report: serde_json::Value,
    pub dir: tempfile::TempDir,
    pub run_dir: PathBuf,
}

/// Runs `armctl demo --json --instance <unique> --out <fresh folder> EXTRA...`.
pub fn run_demo(test: &str, extra: &[&str]) -> DemoRun {
    let dir = tempfile::tempdir().expect("a folder for the demo");
    let (out, report, run_dir) = run_demo_into(test, dir.path(), extra);
    DemoRun {
        out,
        report,
        dir,
        run_dir,
    }
}

/// Runs `armctl demo --json --instance <unique> --out DIR EXTRA...`: its exit, its report
/// and the run folder it made under `dir`.
pub fn run_demo_into(
    test: &str,
    dir: &Path,
    extra: &[&str],
) -> (Output, serde_json::Value, PathBuf) {
    let instance = unique_instance(test);
    let mut args = vec![
        "demo",
        "--json",
        "--instance",
        &instance,
        "--out",
        dir.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let out = run(armctl(), &args, Duration::from_secs(240));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "demo printed no JSON object ({e})\nstdout:\n{}\nstderr:\n{}",
            text(&out.stdout),
            text(&out.stderr)
        )
    });
    let run_dir = PathBuf::from(report["out_dir"].as_str().expect("the report's out_dir"));
    assert!(
        run_dir.parent() == Some(dir),
        "the demo's run folder {} is not a folder of its own under {}",
        run_dir.display(),
        dir.display()
    );
    (out, report, run_dir)
}

/// The default walk (floor, then wall, then ceiling) succeeded step by step and ended
/// with end 0 on the ceiling and end 1 on the wall.
pub fn assert_default_walk_succeeded(demo: &DemoRun, world: &inchworm_kinematics::World) {
    assert!(
        demo.out.status.success(),
        "demo failed\nstdout:\n{}\nstderr:\n{}",
        text(&demo.out.stdout),
        text(&demo.out.stderr)
    );
    let report = &demo.report;
    let steps = report["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 2);
    for (step, base) in steps.iter().zip(&world.bases[1..3]) {
        assert_eq!(step["base"], base.name.as_str());
        assert_eq!(step["outcome"], "succeeded", "{step}");
    }
    assert_eq!(report["final"]["latched"], serde_json::json!([true, true]));
    assert_eq!(
        report["final"]["latched_base"][0],
        world.bases[2].name.as_str()
    );
    assert_eq!(
        report["final"]["latched_base"][1],
        world.bases[1].name.as_str()
    );
}

/// Telemetry as columns of numbers by header name.
pub struct Telemetry {
    pub columns: HashMap<String, usize>,
    pub rows: Vec<Vec<f64>>,
}

impl Telemetry {
    pub fn read(path: &Path) -> Telemetry {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines.next().expect("header");
        let columns = header
            .split(',')
            .enumerate()
            .map(|(i, n)| (n.to_string(), i))
            .collect();
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().expect("number"))
                    .collect()
            })
            .collect();
        Telemetry { columns, rows }
    }

    pub fn get(&self, row: usize, column: &str) -> f64 {
        self.rows[row][*self
            .columns
            .get(column)
            .unwrap_or_else(|| panic!("no column {column}"))]
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// A world file written from a [`inchworm_kinematics::World`], so tests can
/// move or add bases without knowing the preset's numbers.
pub fn world_toml(world: &inchworm_kinematics::World) -> String {
    let v = |x: f64| format!("{x:?}");
    let mut s = format!(
        "name = \"{}\"\nstart_roll = {}\nhome = [{}]\n[envelope]\nposition_tolerance = {}\nangle_tolerance = {}\n",
        world.name,
        v(world.start_roll),
        world.home.iter().map(|x| v(*x)).collect::<Vec<_>>().join(", "),
        v(world.envelope.position_tolerance),
        v(world.envelope.angle_tolerance)
    );
    for b in &world.bases {
        s += &format!(
            "[[base]]\nname = \"{}\"\nposition = [{}, {}, {}]\naxis = [{}, {}, {}]\n",
            b.name,
            v(b.position.x),
            v(b.position.y),
            v(b.position.z),
            v(b.axis.x),
            v(b.axis.y),
            v(b.axis.z)
        );
    }
    s
}

/// A backend (armsim, or armhw) and armd running for one instance; both are killed when
/// dropped.
pub struct Station {
    pub instance: String,
    /// The backend process (armsim unless started [`Station::with_backend`]).
    pub armsim: Option<Running>,
    pub armd: Option<Running>,
    pub out_dir: PathBuf,
}

impl Station {
    /// Starts armsim with `sim_world` and armd with `daemon_world` (file paths or preset names),
    /// and waits until the daemon answers.
    pub fn start(test: &str, sim_world: &str, daemon_world: &str, out_dir: &Path) -> Station {
        Station::with_backend(
            test,
            armsim(),
            &["--world", sim_world],
            daemon_world,
            out_dir,
        )
    }

    /// Starts `backend` (armsim or armhw) with `backend_args`, and armd with `daemon_world`,
    /// on a fresh instance, and waits until the daemon's loop runs.
    pub fn with_backend(
        test: &str,
        backend: &Path,
        backend_args: &[&str],
        daemon_world: &str,
        out_dir: &Path,
    ) -> Station {
        let instance = unique_instance(test);
        let mut args = vec!["--instance", instance.as_str()];
        args.extend_from_slice(backend_args);
        let name = backend
            .file_name()
            .map_or("backend".into(), |n| n.to_string_lossy());
        let backend = Running::spawn(&name, backend, &args);
        let armd = spawn_armd(&instance, daemon_world, out_dir);
        let station = Station {
            instance,
            armsim: Some(backend),
            armd: Some(armd),
            out_dir: out_dir.to_path_buf(),
        };
        // A bound, not a figure: a 10,000-base world (planning_worker.rs) takes armd
        // 45 to 80 s to load on a loaded 2-core machine.
        wait_for_daemon(&station.instance, Duration::from_secs(180));
        station
    }

    /// `armctl ARGS --instance <ours>`.
    pub fn armctl(&self, args: &[&str], limit: Duration) -> Output {
        let mut all: Vec<&str> = args.to_vec();
        all.extend(["--instance", self.instance.as_str()]);
        run(armctl(), &all, limit)
    }

    /// `armctl step BASE --json`, which must be refused: its answer (`outcome`
    /// `rejected`, the `cause`'s name and the `reason`).
    pub fn refused_step(&self, base: &str) -> serde_json::Value {
        let out = self.armctl(&["step", base, "--json"], Duration::from_secs(30));
        assert!(!out.status.success(), "the step to {base} was not refused");
        let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
            panic!(
                "refusal JSON ({e}): {}{}",
                text(&out.stdout),
                text(&out.stderr)
            )
        });
        assert_eq!(answer["outcome"], "rejected", "{answer}");
        answer
    }

    /// `armctl step BASE --json`, which must succeed: its answer.
    pub fn step_succeeds(&self, base: &str, limit: Duration) -> serde_json::Value {
        let step = self.armctl(&["step", base, "--json"], limit);
        assert!(
            step.status.success(),
            "{}{}",
            text(&step.stdout),
            text(&step.stderr)
        );
        let answer = stdout_json(&step);
        assert_eq!(answer["outcome"], "succeeded", "{answer}");
        answer
    }

    pub fn status(&self) -> serde_json::Value {
        let out = self.armctl(&["status", "--json"], Duration::from_secs(20));
        assert!(out.status.success(), "status failed: {}", text(&out.stderr));
        serde_json::from_slice(&out.stdout).expect("status JSON")
    }

    /// SIGTERM to armd; returns its exit status and stderr.
    pub fn terminate_daemon(&mut self) -> (ExitStatus, String) {
        let armd = self.armd.take().expect("armd running");
        armd.signal(libc::SIGTERM);
        let (status, _out, err) = armd.wait_with_output(Duration::from_secs(30));
        (status, err)
    }
}

/// The newest run folder armd made under its `--out` folder (`<out>/latest`).
pub fn latest_run(out: &Path) -> PathBuf {
    out.join("latest")
}

/// The latency figures armd records, by file name.
pub use inchworm_protocol::LATENCY_FIGURES as FIGURES;

/// Asserts that `dir` holds `<figure>.hlog` and `<figure>.hgrm` for every figure.
pub fn assert_histogram_files(dir: &Path) {
    for name in FIGURES {
        for ext in ["hlog", "hgrm"] {
            let path = dir.join(format!("{name}.{ext}"));
            assert!(path.exists(), "{} missing", path.display());
        }
    }
}

impl Station {
    /// armd alone on a fresh instance (for a backend the test plays itself), not waited for.
    pub fn daemon_only(test: &str, out_dir: &Path) -> Station {
        let instance = unique_instance(test);
        let armd = spawn_armd(&instance, "default", out_dir);
        Station {
            instance,
            armsim: None,
            armd: Some(armd),
            out_dir: out_dir.to_path_buf(),
        }
    }

    /// Starts (another) armsim on this instance with the default arm and world.
    pub fn spawn_armsim(&self) -> Running {
        Running::spawn("armsim", armsim(), &["--instance", &self.instance])
    }

    /// Starts (another) armd on this instance writing into `out_dir`.
    pub fn spawn_armd(&self, out_dir: &Path) -> Running {
        spawn_armd(&self.instance, "default", out_dir)
    }

    /// Polls `armctl status --json` until `done` holds; panics after `limit` with the last status.
    pub fn wait_status(
        &self,
        limit: Duration,
        done: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let start = Instant::now();
        loop {
            let out = self.armctl(&["status", "--json"], Duration::from_secs(20));
            let status: Option<serde_json::Value> = out
                .status
                .success()
                .then(|| serde_json::from_slice(&out.stdout).expect("status JSON"));
            if let Some(s) = &status {
                if done(s) {
                    return s.clone();
                }
            }
            if start.elapsed() > limit {
                panic!("status never met the condition within {limit:?}; last: {status:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// armd's (and `armctl bench`'s) flags for no real-time settings: the hosting harness's,
/// so a test station runs as a hosted one does, unprivileged and beside others.
pub use inchworm_hosting::UNPRIVILEGED_ARMD_FLAGS;

/// armd on `instance` with `world`, writing into `out_dir`, without real-time settings
/// (tests run unprivileged and side by side), not waited for.
pub fn spawn_armd(instance: &str, world: &str, out_dir: &Path) -> Running {
    let out = out_dir.to_str().expect("utf-8 path");
    let mut args = vec!["--instance", instance, "--world", world, "--out", out];
    args.extend(UNPRIVILEGED_ARMD_FLAGS);
    Running::spawn("armd", armd(), &args)
}

/// The joints a status JSON holds under `key` (`q_commanded`, `q_measured`).
pub fn joints(status: &serde_json::Value, key: &str) -> Vec<f64> {
    status[key]
        .as_array()
        .unwrap_or_else(|| panic!("status has no {key}"))
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect()
}

/// The largest gap between the commanded and the measured joints in a status.
pub fn tracking_gap(status: &serde_json::Value) -> f64 {
    joints(status, "q_commanded")
        .iter()
        .zip(joints(status, "q_measured"))
        .map(|(c, m)| (c - m).abs())
        .fold(0.0, f64::max)
}

/// The built-in arm and station (`default`, `default`).
pub fn default_presets() -> (inchworm_kinematics::ArmModel, inchworm_kinematics::World) {
    (
        inchworm_kinematics::ArmModel::preset("default").expect("the default arm"),
        inchworm_kinematics::World::preset("default").expect("the default world"),
    )
}

/// A command that failed and said `words` on stdout.
pub fn assert_refused_saying(out: &Output, words: &str) {
    assert!(!out.status.success(), "not refused: {}", text(&out.stdout));
    assert!(text(&out.stdout).contains(words), "{}", text(&out.stdout));
}

/// What a command printed on stdout, as JSON (its stdout and stderr in the panic if not).
pub fn stdout_json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\n{}",
            text(&out.stdout),
            text(&out.stderr)
        )
    })
}
