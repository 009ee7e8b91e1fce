//! armd and a simulator (chosen by name from `inchworm_sim::SIMULATORS`)
//! hosted in this process, each on its own thread, still talking over
//! iceoryx2; used by `armctl demo` and `armctl bench`. When both have stopped, the replay
//! page `walk.html` is written from the daemon's run folder (the daemon writes only its
//! records).
use crate::daemon_link::DaemonLink;
use inchworm_backend::{RunConfig, RunError, RunReport, WaitMode};
use inchworm_daemon::rt::rt_settings::RtRequest;
use inchworm_daemon::{DaemonConfig, DaemonReport, OutDir};
use inchworm_kinematics::{ArmModel, World};
use inchworm_sim::SIMULATORS;
use inchworm_walk_page::{write_replay_page, PageError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// What to host.
pub struct HostedConfig<'a> {
    pub instance: String,
    pub model: &'a ArmModel,
    pub world: &'a World,
    /// The simulator's name in `inchworm_sim::SIMULATORS`.
    pub backend: &'a str,
    pub rate_hz: f64,
    pub wait: WaitMode,
    pub rt: RtRequest,
    /// Where the daemon writes its telemetry and histograms: this folder, or a new run
    /// folder under it.
    pub out_dir: OutDir,
}

/// What a hosted run leaves: the daemon's report and the replay page written from its files.
pub struct HostedReport {
    pub daemon: DaemonReport,
    /// `walk.html` (and what it warns about), or why there is none.
    pub page: Result<(PathBuf, Vec<String>), PageError>,
}

/// The simulator and the daemon, each on its own thread, and a link to the daemon.
pub struct HostedStation {
    sim_stop: Arc<AtomicBool>,
    sim: JoinHandle<Result<RunReport, RunError>>,
    daemon_stop: Arc<AtomicBool>,
    daemon: JoinHandle<Result<DaemonReport, inchworm_daemon::DaemonError>>,
    instance: String,
    link: Option<DaemonLink>,
    /// The arm and world the replay page is drawn with.
    model: ArmModel,
    world: World,
}

impl HostedStation {
    /// Starts both and waits until the daemon publishes status.
    pub fn start(spec: HostedConfig) -> Result<HostedStation, String> {
        let instance = spec.instance;
        let sim_stop = Arc::new(AtomicBool::new(false));
        let backend = SIMULATORS.make(spec.backend).map_err(|e| e.to_string())?;
        let sim = {
            let cfg = RunConfig {
                instance: instance.clone(),
                arm: spec.model.clone(),
                world: spec.world.clone(),
                wait: spec.wait,
            };
            let stop = sim_stop.clone();
            std::thread::Builder::new()
                .name("armsim".into())
                .spawn(move || inchworm_backend::run(cfg, backend, &stop))
                .map_err(|e| format!("cannot start the simulator thread: {e}"))?
        };
        let daemon_stop = Arc::new(AtomicBool::new(false));
        let mut cfg = DaemonConfig::new(&instance, spec.model.clone(), spec.world.clone());
        cfg.rate_hz = spec.rate_hz;
        cfg.out_dir = spec.out_dir;
        cfg.log_events = false;
        cfg.rt = spec.rt;
        let stop = daemon_stop.clone();
        let daemon = std::thread::Builder::new()
            .name("armd".into())
            .spawn(move || inchworm_daemon::run(cfg, stop));
        let daemon = match daemon {
            Ok(d) => d,
            Err(e) => {
                sim_stop.store(true, Ordering::SeqCst);
                let _ = sim.join();
                return Err(format!("cannot start the daemon thread: {e}"));
            }
        };
        let mut station = HostedStation {
            sim_stop,
            sim,
            daemon_stop,
            daemon,
            instance,
            link: None,
            model: spec.model.clone(),
            world: spec.world.clone(),
        };
        // armd answers while it waits for its backend: ready once its loop runs.
        let link = DaemonLink::open(&station.instance).and_then(|mut link| {
            link.wait_until_running(Duration::from_secs(15))?;
            Ok(link)
        });
        match link {
            Ok(link) => station.link = Some(link),
            Err(e) => {
                let stopped = station.stop();
                return Err(match stopped {
                    Err(stop_error) => stop_error,
                    Ok(_) => e.to_string(),
                });
            }
        }
        Ok(station)
    }

    /// The link to the hosted daemon.
    pub fn link(&mut self) -> &mut DaemonLink {
        self.link.as_mut().expect("a started station has a link")
    }

    /// Stops the daemon (it decelerates to a hold, writes its files), then the simulator,
    /// then writes the replay page from the daemon's files.
    pub fn stop(mut self) -> Result<HostedReport, String> {
        self.link = None;
        self.daemon_stop.store(true, Ordering::SeqCst);
        let daemon = self
            .daemon
            .join()
            .map_err(|_| "the daemon thread panicked".to_string());
        self.sim_stop.store(true, Ordering::SeqCst);
        let sim = self
            .sim
            .join()
            .map_err(|_| "the simulator thread panicked".to_string());
        let report = daemon?.map_err(|e| format!("armd on `{}`: {e}", self.instance))?;
        sim?.map_err(|e| format!("armsim on `{}`: {e}", self.instance))?;
        let page = write_replay_page(&report.out_dir, &self.model, &self.world);
        Ok(HostedReport {
            daemon: report,
            page,
        })
    }
}
