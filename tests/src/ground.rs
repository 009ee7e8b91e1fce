//! Two hosts for the ground-station tests: network namespaces joined by a veth pair
//! (the arm's host with armsim, armd and armgw; the ground with armctl), made and
//! removed by the test; or, where namespaces cannot be made, two loopback addresses.
use crate::{armctl, armd, armsim, build, run, text, unique_instance, Running};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Path of `armgw`, built on first use.
pub fn armgw() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armgw"))
}

/// Path of `armgw-probe` (status ages and watchers for the figures), built on first use.
pub fn probe() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| build("armgw-probe"))
}

/// Port armgw listens on in these tests.
pub const PORT: u16 = 7447;

fn ip(args: &[&str]) -> Result<(), String> {
    static IP: OnceLock<Option<PathBuf>> = OnceLock::new();
    let program = IP
        .get_or_init(|| crate::debian_tool::find_or_install("ip", "iproute2"))
        .as_ref()
        .ok_or("no `ip` (Debian's iproute2) and no apt-get to install it")?;
    let out = Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            text(&out.stderr).trim()
        ))
    }
}

/// The two hosts.
pub struct TwoHosts {
    /// Namespace names (arm, ground), or `None` on the loopback fallback.
    namespaces: Option<(String, String)>,
    /// The arm side's end of the veth pair (in the arm's namespace).
    arm_dev: String,
    pub arm_addr: String,
    pub ground_addr: String,
}

impl TwoHosts {
    /// Makes the namespaces and the veth pair; falls back to 127.0.0.2 (arm) and
    /// 127.0.0.3 (ground) on this host's loopback, saying so, when it cannot.
    pub fn make() -> TwoHosts {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let tag = format!("{}{n}", std::process::id() % 100_000);
        let (arm, ground) = (format!("iwa{tag}"), format!("iwg{tag}"));
        let (arm_dev, ground_dev) = (format!("iwa{tag}"), format!("iwg{tag}"));
        // A /30 of its own per pair, so tests side by side never share a subnet.
        let subnet = (std::process::id() % 200 + n * 7) % 250;
        let arm_addr = format!("10.213.{subnet}.1");
        let ground_addr = format!("10.213.{subnet}.2");
        let made = (|| {
            ip(&["netns", "add", &arm])?;
            ip(&["netns", "add", &ground])?;
            ip(&[
                "link",
                "add",
                &arm_dev,
                "type",
                "veth",
                "peer",
                "name",
                &ground_dev,
            ])?;
            ip(&["link", "set", &arm_dev, "netns", &arm])?;
            ip(&["link", "set", &ground_dev, "netns", &ground])?;
            for (ns, dev, addr) in [
                (&arm, &arm_dev, &arm_addr),
                (&ground, &ground_dev, &ground_addr),
            ] {
                ip(&["-n", ns, "addr", "add", &format!("{addr}/24"), "dev", dev])?;
                ip(&["-n", ns, "link", "set", dev, "up"])?;
                ip(&["-n", ns, "link", "set", "lo", "up"])?;
            }
            Ok::<(), String>(())
        })();
        match made {
            Ok(()) => TwoHosts {
                namespaces: Some((arm, ground)),
                arm_dev,
                arm_addr,
                ground_addr,
            },
            Err(e) => {
                let _ = ip(&["netns", "del", &arm]);
                let _ = ip(&["netns", "del", &ground]);
                eprintln!("ground tests: cannot make network namespaces ({e}); falling back to 127.0.0.2 (arm) and 127.0.0.3 (ground) on loopback: no link cut, no netem");
                TwoHosts {
                    namespaces: None,
                    arm_dev: "lo".into(),
                    arm_addr: "127.0.0.2".into(),
                    ground_addr: "127.0.0.3".into(),
                }
            }
        }
    }

    pub fn has_namespaces(&self) -> bool {
        self.namespaces.is_some()
    }

    fn wrap<'a>(
        &'a self,
        ns: Option<&'a str>,
        program: &'a Path,
        args: &[&'a str],
    ) -> (PathBuf, Vec<String>) {
        match ns {
            Some(ns) => {
                let mut all = vec![
                    "netns".to_string(),
                    "exec".into(),
                    ns.into(),
                    program.display().to_string(),
                ];
                all.extend(args.iter().map(|a| a.to_string()));
                (PathBuf::from("ip"), all)
            }
            None => (
                program.to_path_buf(),
                args.iter().map(|a| a.to_string()).collect(),
            ),
        }
    }

    fn arm_ns(&self) -> Option<&str> {
        self.namespaces.as_ref().map(|(a, _)| a.as_str())
    }

    fn ground_ns(&self) -> Option<&str> {
        self.namespaces.as_ref().map(|(_, g)| g.as_str())
    }

    /// Starts `program` on the arm's host.
    pub fn spawn_on_arm(&self, name: &str, program: &Path, args: &[&str]) -> Running {
        let (p, a) = self.wrap(self.arm_ns(), program, args);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        Running::spawn(name, &p, &a)
    }

    /// Starts `program` on the ground.
    pub fn spawn_on_ground(&self, name: &str, program: &Path, args: &[&str]) -> Running {
        let (p, a) = self.wrap(self.ground_ns(), program, args);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        Running::spawn(name, &p, &a)
    }

    /// Runs `program` on the arm's host to its end (at most `limit`).
    pub fn run_on_arm(&self, program: &Path, args: &[&str], limit: Duration) -> Output {
        let (p, a) = self.wrap(self.arm_ns(), program, args);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        run(&p, &a, limit)
    }

    /// Runs `program` on the ground to its end (at most `limit`).
    pub fn run_on_ground(&self, program: &Path, args: &[&str], limit: Duration) -> Output {
        let (p, a) = self.wrap(self.ground_ns(), program, args);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        run(&p, &a, limit)
    }

    fn arm_ip(&self, args: &[&str]) -> Result<(), String> {
        let ns = self
            .arm_ns()
            .ok_or("no namespaces: the loopback fallback cannot cut or delay the link")?;
        let mut all = vec!["-n", ns];
        all.extend_from_slice(args);
        ip(&all)
    }

    /// Brings the arm side of the veth down (the link is cut) or up again.
    pub fn set_link(&self, up: bool) {
        self.arm_ip(&["link", "set", &self.arm_dev, if up { "up" } else { "down" }])
            .unwrap_or_else(|e| panic!("{e}"));
    }

    /// Delays every packet leaving the arm's host by `ms` (tc netem; 0 removes it).
    /// Fails on a kernel built without netem (`Specified qdisc kind is unknown`).
    pub fn netem_delay(&self, ms: u32) -> Result<(), String> {
        let dev = self.arm_dev.clone();
        let delay = format!("{ms}ms");
        let args: Vec<&str> = if ms == 0 {
            vec!["qdisc", "del", "dev", &dev, "root"]
        } else {
            vec![
                "qdisc", "replace", "dev", &dev, "root", "netem", "delay", &delay,
            ]
        };
        let ns = self.arm_ns().ok_or("netem needs the namespaces")?;
        let out = Command::new("ip")
            .args(["netns", "exec", ns, "tc"])
            .args(&args)
            .output()
            .map_err(|e| format!("tc: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "tc {}: {}",
                args.join(" "),
                text(&out.stderr).trim()
            ))
        }
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        if let Some((arm, ground)) = &self.namespaces {
            // Deleting a namespace deletes its end of the veth, and so the pair.
            let _ = ip(&["netns", "del", arm]);
            let _ = ip(&["netns", "del", ground]);
        }
    }
}

impl Drop for ArmHost {
    fn drop(&mut self) {
        for mut p in [self.armgw.take(), self.armd.take(), self.armsim.take()]
            .into_iter()
            .flatten()
        {
            p.signal(libc::SIGTERM);
            let start = Instant::now();
            while let Some(child) = p.child.as_mut() {
                if matches!(child.try_wait(), Ok(Some(_)))
                    || start.elapsed() > Duration::from_secs(10)
                {
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            // Running's own drop kills what is left.
        }
        // The daemon's stance record and the instance's lock files, this test's only.
        let dir = inchworm_protocol::default_location();
        if let Ok(entries) = std::fs::read_dir(&dir) {
            let prefix = format!("{}.", self.instance);
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// Test certificates from `deploy/make-test-certs.sh`, for a gateway at `address`.
pub fn make_certs(dir: &Path, address: &str) {
    crate::debian_tool::debian_tool("openssl", "openssl");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/make-test-certs.sh");
    let out = run(
        Path::new("sh"),
        &[script.to_str().unwrap(), dir.to_str().unwrap(), address],
        Duration::from_secs(60),
    );
    assert!(
        out.status.success(),
        "make-test-certs.sh: {}",
        text(&out.stderr)
    );
}

/// armsim, armd and armgw on the arm's host, with certificates for the three roles.
/// Fields drop in order: the processes end before their namespaces go.
pub struct ArmHost {
    pub armgw: Option<Running>,
    pub armd: Option<Running>,
    pub armsim: Option<Running>,
    pub instance: String,
    pub certs: tempfile::TempDir,
    pub out: tempfile::TempDir,
    pub locator: String,
    pub hosts: TwoHosts,
}

impl ArmHost {
    pub fn start(test: &str) -> ArmHost {
        ArmHost::start_at(test, 0)
    }

    /// With armd's loop at SCHED_FIFO `rt_priority` (1 to 99), as on a real arm host,
    /// so that what else runs on this one machine (the "ground" is the same CPUs)
    /// preempts it no more than a real host's other work would.
    pub fn start_realtime(test: &str, rt_priority: u8) -> ArmHost {
        ArmHost::start_at(test, rt_priority)
    }

    fn start_at(test: &str, rt_priority: u8) -> ArmHost {
        let hosts = TwoHosts::make();
        let instance = unique_instance(test);
        let certs = tempfile::tempdir().unwrap();
        make_certs(certs.path(), &hosts.arm_addr);
        let out = tempfile::tempdir().unwrap();
        let armsim = hosts.spawn_on_arm("armsim", armsim(), &["--instance", &instance]);
        let out_dir = out.path().to_str().unwrap().to_string();
        let armd = hosts.spawn_on_arm(
            "armd",
            armd(),
            &[
                "--instance",
                &instance,
                "--out",
                &out_dir,
                "--rt-priority",
                &rt_priority.to_string(),
                "--no-mlock",
            ],
        );
        let listen = format!("tls/{}:{PORT}", hosts.arm_addr);
        let gw_dir = certs.path().join("gateway");
        let roles = certs.path().join("roles.toml");
        let armgw = hosts.spawn_on_arm(
            "armgw",
            armgw(),
            &[
                "--instance",
                &instance,
                "--listen",
                &listen,
                "--tls-dir",
                gw_dir.to_str().unwrap(),
                "--roles",
                roles.to_str().unwrap(),
            ],
        );
        let host = ArmHost {
            armgw: Some(armgw),
            armd: Some(armd),
            armsim: Some(armsim),
            instance,
            certs,
            out,
            locator: listen,
            hosts,
        };
        host.wait_local(Duration::from_secs(60), |s| s["phase"] == "idle");
        host
    }

    /// A locator on which what armgw sends reaches the ground `ms` later: armgw's own
    /// with tc netem on the arm's veth, or, on a kernel without netem, through
    /// [`ArmHost::relay`]. Returns the locator, the relay if any, and which it is.
    /// With `ms` 0: armgw's own locator as it is.
    pub fn delayed(&self, ms: u32) -> (String, Option<Running>, &'static str) {
        if ms == 0 {
            return (self.locator.clone(), None, "direct");
        }
        match self.hosts.netem_delay(ms) {
            Ok(()) => (self.locator.clone(), None, "netem"),
            Err(e) => {
                assert!(
                    e.contains("qdisc kind is unknown"),
                    "tc netem failed otherwise than for want of netem: {e}"
                );
                let (locator, relay) = self.relay(ms);
                (locator, Some(relay), "relay")
            }
        }
    }

    /// armgw-probe's relay on the arm's host (port `PORT + 1 + ms`), holding back the
    /// bytes from armgw by `ms`; its locator and the process (stop it after use).
    pub fn relay(&self, ms: u32) -> (String, Running) {
        let port = PORT + 1 + ms as u16;
        let listen = format!("{}:{port}", self.hosts.arm_addr);
        let to = format!("{}:{PORT}", self.hosts.arm_addr);
        let relay = self.hosts.spawn_on_arm(
            "relay",
            probe(),
            &["relay", &listen, &to, "--delay-ms", &ms.to_string()],
        );
        std::thread::sleep(Duration::from_millis(300));
        (format!("tls/{listen}"), relay)
    }

    /// `armctl ARGS` on the arm's host, the local way.
    pub fn local(&self, args: &[&str], limit: Duration) -> Output {
        let mut all = args.to_vec();
        all.extend(["--instance", self.instance.as_str()]);
        self.hosts.run_on_arm(armctl(), &all, limit)
    }

    /// `armctl --connect ... ARGS` on the ground as a console of `role`.
    pub fn ground_args(&self, role: &str, args: &[&str]) -> Vec<String> {
        let dir = self.certs.path().join(role);
        let mut all: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        all.extend([
            "--instance".into(),
            self.instance.clone(),
            "--connect".into(),
            self.locator.clone(),
            "--tls-dir".into(),
            dir.display().to_string(),
        ]);
        all
    }

    pub fn ground(&self, role: &str, args: &[&str], limit: Duration) -> Output {
        let all = self.ground_args(role, args);
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        self.hosts.run_on_ground(armctl(), &all, limit)
    }

    pub fn spawn_ground(&self, name: &str, role: &str, args: &[&str]) -> Running {
        let all = self.ground_args(role, args);
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        self.hosts.spawn_on_ground(name, armctl(), &all)
    }

    pub fn local_status(&self) -> serde_json::Value {
        let out = self.local(&["status", "--json"], Duration::from_secs(20));
        assert!(
            out.status.success(),
            "local status failed: {}",
            text(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("status JSON")
    }

    /// As [`ArmHost::wait_local`] while `client` runs: panics with the client's
    /// output if it ends before `done` holds.
    pub fn wait_local_during(
        &self,
        client: &mut Running,
        limit: Duration,
        done: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        self.poll_local(Some(client), limit, done)
    }

    /// Polls the local status until `done` holds; panics after `limit`.
    pub fn wait_local(
        &self,
        limit: Duration,
        done: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        self.poll_local(None, limit, done)
    }

    fn poll_local(
        &self,
        mut client: Option<&mut Running>,
        limit: Duration,
        done: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let start = Instant::now();
        loop {
            let out = self.local(&["status", "--json"], Duration::from_secs(20));
            let last = if out.status.success() {
                let s: serde_json::Value =
                    serde_json::from_slice(&out.stdout).expect("status JSON");
                if done(&s) {
                    return s;
                }
                s.to_string()
            } else {
                format!("no local status: {}", text(&out.stderr))
            };
            if let Some(client) = client
                .as_deref_mut()
                .and_then(|c| c.has_exited().then_some(c))
            {
                let name = client.name.clone();
                let ended = Running {
                    child: client.child.take(),
                    name: name.clone(),
                };
                let (status, out, err) = ended.wait_with_output(Duration::from_secs(5));
                panic!("{name} ended ({status}) before the status met the condition\nstdout:\n{out}\nstderr:\n{err}\nlast status: {last}");
            }
            if start.elapsed() > limit {
                panic!("the local status never met the condition within {limit:?}; last: {last}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}
