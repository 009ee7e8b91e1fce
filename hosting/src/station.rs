//! armd and a backend hosted in this process, each on its own thread.
use inchworm_backend::{
    ActiveDriver, Backend, BackendError, BackendSetup, Driver, RunConfig, RunError, RunReport,
    UnknownBackend, WaitMode,
};
use inchworm_daemon::rt::rt_settings::RtRequest;
use inchworm_daemon::{DaemonConfig, DaemonError, DaemonReport, OutDir};
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::{CommandClient, Node, OpenError, ReceiveError, Status, TopicSubscriber};
use inchworm_sim::SIMULATORS;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// armd's flags for the real-time request of [`unprivileged_rt`]: the default scheduler and
/// no memory lock, so tests and hosted runs go unprivileged and side by side.
pub const UNPRIVILEGED_ARMD_FLAGS: [&str; 3] = ["--rt-priority", "0", "--no-mlock"];

/// The real-time request of a station that runs unprivileged and beside others (tests, the
/// soak): the default scheduler, no memory lock, the rest as armd asks by default.
pub fn unprivileged_rt() -> RtRequest {
    RtRequest {
        fifo_priority: None,
        lock_memory: false,
        ..RtRequest::default()
    }
}

/// How often the readiness wait looks at the daemon's status.
const READY_POLL: Duration = Duration::from_millis(10);

/// Which backend the station hosts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostedBackend {
    /// A simulator by its name in `inchworm_sim::SIMULATORS`.
    Simulator(String),
    /// None: the caller plays the backend itself (a scripted one), started before the station.
    External,
}

/// What to host.
#[derive(Debug, Clone)]
pub struct StationSpec {
    pub instance: String,
    pub model: ArmModel,
    pub world: World,
    pub backend: HostedBackend,
    /// The loop's rate (`None`: the daemon's default).
    pub rate_hz: Option<f64>,
    /// How the hosted backend waits for setpoints.
    pub wait: WaitMode,
    pub rt: RtRequest,
    /// Where the daemon writes its records (`None`: the daemon's default, a new run folder
    /// under `out/<instance>`).
    pub out_dir: Option<OutDir>,
    /// How long [`HostedStation::start`] waits for the daemon's loop to run.
    pub ready_limit: Duration,
}

impl StationSpec {
    /// The default simulator, the daemon's rate and run folder, unprivileged.
    pub fn new(instance: &str, model: ArmModel, world: World) -> StationSpec {
        StationSpec {
            instance: instance.to_string(),
            model,
            world,
            backend: HostedBackend::Simulator(SIMULATORS.default_name().to_string()),
            rate_hz: None,
            wait: WaitMode::default(),
            rt: unprivileged_rt(),
            out_dir: None,
            ready_limit: Duration::from_secs(60),
        }
    }

    /// The daemon's configuration for this station (events are not logged: the host prints).
    pub fn daemon_config(&self) -> DaemonConfig {
        let mut config = DaemonConfig::new(&self.instance, self.model.clone(), self.world.clone());
        if let Some(rate_hz) = self.rate_hz {
            config.rate_hz = rate_hz;
        }
        if let Some(out_dir) = &self.out_dir {
            config.out_dir = out_dir.clone();
        }
        config.log_events = false;
        config.rt = self.rt;
        config
    }

    /// The backend runner's configuration for this station.
    pub fn backend_config(&self) -> RunConfig {
        RunConfig {
            instance: self.instance.clone(),
            arm: self.model.clone(),
            world: self.world.clone(),
            wait: self.wait,
        }
    }
}

/// `backend` configured for `model` in `world` and activated at the world's start at
/// `now_ns`, for a caller that drives it on its own clock (the soak).
pub fn active_driver<B: Backend>(
    backend: B,
    model: &ArmModel,
    world: &World,
    now_ns: u64,
) -> Result<ActiveDriver<B::Configured>, BackendError> {
    Driver::new(backend).start(
        BackendSetup::at_world_start(model.clone(), world.clone()),
        now_ns,
    )
}

/// Why the daemon was not seen running.
#[derive(Debug, thiserror::Error)]
pub enum ReadyError {
    #[error("cannot open the ports of `{instance}`: {source}")]
    Open {
        instance: String,
        #[source]
        source: OpenError,
    },
    #[error("cannot read the status of `{instance}`: {source}")]
    Receive {
        instance: String,
        #[source]
        source: ReceiveError,
    },
    #[error("armd on `{instance}` did not run its loop within {limit:?}")]
    NotRunning { instance: String, limit: Duration },
    #[error("armd on `{instance}` ended before its loop ran")]
    Ended { instance: String },
}

/// Why a station did not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error(transparent)]
    UnknownBackend(#[from] UnknownBackend),
    #[error("cannot start the {thread} thread: {source}")]
    Thread {
        thread: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Ready(#[from] ReadyError),
    /// The daemon or the backend ended while the station started: why.
    #[error(transparent)]
    Ended(#[from] StopError),
}

/// Why a station's run did not end cleanly.
#[derive(Debug, thiserror::Error)]
pub enum StopError {
    #[error("the {thread} thread panicked")]
    Panicked { thread: &'static str },
    #[error("armd on `{instance}`: {source}")]
    Daemon {
        instance: String,
        #[source]
        source: Box<DaemonError>,
    },
    #[error("armsim on `{instance}`: {source}")]
    Backend {
        instance: String,
        #[source]
        source: Box<RunError>,
    },
}

/// What a hosted run leaves.
pub struct HostedReport {
    pub daemon: DaemonReport,
    /// The hosted backend's report (`None` for an external backend, or one stopped before).
    pub backend: Option<RunReport>,
}

/// A thread and the flag that stops it.
struct Hosted<T> {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<T>,
}

impl<T: Send + 'static> Hosted<T> {
    fn spawn(
        thread: &'static str,
        name: &str,
        run: impl FnOnce(Arc<AtomicBool>) -> T + Send + 'static,
    ) -> Result<Hosted<T>, StartError> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || run(flag))
            .map_err(|source| StartError::Thread { thread, source })?;
        Ok(Hosted { stop, handle })
    }

    /// Sets the stop flag and joins the thread.
    fn stop(self, thread: &'static str) -> Result<T, StopError> {
        self.stop.store(true, Ordering::SeqCst);
        self.handle
            .join()
            .map_err(|_| StopError::Panicked { thread })
    }
}

type DaemonThread = Hosted<Result<DaemonReport, DaemonError>>;
type BackendThread = Hosted<Result<RunReport, RunError>>;

/// The daemon and (unless external) the backend, each on its own thread.
pub struct HostedStation {
    instance: String,
    daemon: Option<DaemonThread>,
    backend: Option<BackendThread>,
    spec: StationSpec,
}

impl HostedStation {
    /// Starts the backend, then the daemon, and waits until the daemon's loop runs.
    pub fn start(spec: StationSpec) -> Result<HostedStation, StartError> {
        let mut station = HostedStation {
            instance: spec.instance.clone(),
            daemon: None,
            backend: None,
            spec,
        };
        if let HostedBackend::Simulator(name) = station.spec.backend.clone() {
            station.start_backend(&name)?;
        }
        let config = station.spec.daemon_config();
        let daemon = Hosted::spawn("daemon", "armd", move |stop| {
            inchworm_daemon::run(config, stop)
        });
        match daemon {
            Ok(daemon) => station.daemon = Some(daemon),
            Err(e) => {
                station.stop_backend().ok();
                return Err(e);
            }
        }
        let (limit, instance) = (station.spec.ready_limit, station.instance.clone());
        let ended = || {
            station
                .daemon
                .as_ref()
                .is_none_or(|d| d.handle.is_finished())
        };
        match wait_until(&instance, limit, ended) {
            Ok(_) => Ok(station),
            Err(ReadyError::Ended { .. }) => match station.stop() {
                Err(why) => Err(StartError::Ended(why)),
                Ok(_) => Err(ReadyError::Ended { instance }.into()),
            },
            Err(e) => {
                // The daemon's own failure says more than the wait's, if it failed.
                station.stop().map_err(StartError::Ended)?;
                Err(e.into())
            }
        }
    }

    /// The instance the station serves.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// Starts the simulator `name` on the station's instance (a new incarnation after
    /// [`HostedStation::stop_backend`]).
    pub fn start_backend(&mut self, name: &str) -> Result<(), StartError> {
        let backend = SIMULATORS.make(name)?;
        let config = self.spec.backend_config();
        self.backend = Some(Hosted::spawn("simulator", "armsim", move |stop| {
            inchworm_backend::run(config, backend, &stop)
        })?);
        Ok(())
    }

    /// Stops the hosted backend (its loop ends, its ports close); the daemon runs on.
    pub fn stop_backend(&mut self) -> Result<Option<RunReport>, StopError> {
        let Some(backend) = self.backend.take() else {
            return Ok(None);
        };
        let report = backend
            .stop("simulator")?
            .map_err(|source| StopError::Backend {
                instance: self.instance.clone(),
                source: Box::new(source),
            })?;
        Ok(Some(report))
    }

    /// Stops the daemon (it decelerates to a hold, writes its files), then the backend.
    pub fn stop(mut self) -> Result<HostedReport, StopError> {
        let daemon = match self.daemon.take() {
            Some(daemon) => daemon.stop("daemon"),
            None => Err(StopError::Panicked { thread: "daemon" }),
        };
        let backend = self.stop_backend();
        let daemon = daemon?.map_err(|source| StopError::Daemon {
            instance: self.instance.clone(),
            source: Box::new(source),
        })?;
        Ok(HostedReport {
            daemon,
            backend: backend?,
        })
    }
}

impl Drop for HostedStation {
    /// A station dropped unstopped (a failed test) leaves no thread behind.
    fn drop(&mut self) {
        if let Some(daemon) = self.daemon.take() {
            let _ = daemon.stop("daemon");
        }
        let _ = self.stop_backend();
    }
}

/// Waits until the daemon on `instance` answers commands and its loop runs (see
/// [`Status::loop_running`]), at most `limit`; returns that status.
pub fn wait_until_running(instance: &str, limit: Duration) -> Result<Status, ReadyError> {
    wait_until(instance, limit, || false)
}

fn wait_until(
    instance: &str,
    limit: Duration,
    ended: impl Fn() -> bool,
) -> Result<Status, ReadyError> {
    let open_error = |source| ReadyError::Open {
        instance: instance.to_string(),
        source,
    };
    let node = Node::open(instance).map_err(open_error)?;
    let client = CommandClient::open(&node).map_err(open_error)?;
    let status = TopicSubscriber::<Status>::open(&node).map_err(open_error)?;
    let start = Instant::now();
    loop {
        let latest = status.latest().map_err(|source| ReadyError::Receive {
            instance: instance.to_string(),
            source,
        })?;
        if let Some(s) = latest.filter(|s| s.loop_running() && client.daemon_present()) {
            return Ok(s);
        }
        if ended() {
            return Err(ReadyError::Ended {
                instance: instance.to_string(),
            });
        }
        if start.elapsed() >= limit {
            return Err(ReadyError::NotRunning {
                instance: instance.to_string(),
                limit,
            });
        }
        std::thread::sleep(READY_POLL);
    }
}
