//! armd and a simulator hosted in this process through the one harness
//! (`inchworm_hosting`), and a link to the daemon; used by `armctl demo` and `armctl bench`.
//! When both have stopped, the replay page `walk.html` is written from the daemon's run
//! folder (the daemon writes only its records).
use crate::daemon_link::{DaemonLink, LinkError};
use clap::Args;
use inchworm_backend::WaitMode;
use inchworm_daemon::rt::rt_settings::RtRequest;
use inchworm_daemon::{DaemonReport, OutDir};
use inchworm_hosting::{HostedBackend, StartError, StationSpec, StopError};
use inchworm_kinematics::{ArmModel, World};
use inchworm_walk_page::{write_replay_page, PageError};
use std::path::PathBuf;
use std::time::Duration;

/// How long a hosted daemon may take to run its loop.
const READY_LIMIT: Duration = Duration::from_secs(60);

/// The flags `armctl demo` and `armctl bench` share: the arm and the world (the walk
/// visits the world's first three bases) and the simulator the hosted daemon drives.
#[derive(Debug, Args)]
pub struct HostedArgs {
    /// `--arm` and `--world`.
    #[command(flatten)]
    pub setup: inchworm_cli_args::SetupArgs,
    /// The simulator the daemon drives.
    #[command(flatten)]
    pub backend: inchworm_sim::SimulatorArg,
}

/// A hosted run's instance: the global `--instance`, or `<walk>-<process id>` so that a
/// hosted run never meets a running daemon.
pub fn hosted_instance(instance: &Option<String>, walk: &str) -> String {
    instance
        .clone()
        .unwrap_or_else(|| format!("{walk}-{}", std::process::id()))
}

/// What every hosted station of a run shares: the arm, the world, the simulator, the
/// rate, the wait mode and the real-time request.
#[derive(Clone, Copy)]
pub struct HostedSetup<'a> {
    pub model: &'a ArmModel,
    pub world: &'a World,
    /// The simulator's name in `inchworm_sim::SIMULATORS`.
    pub backend: &'a str,
    pub rate_hz: f64,
    pub wait: WaitMode,
    pub rt: RtRequest,
}

/// What to host.
pub struct HostedConfig<'a> {
    pub instance: String,
    pub setup: HostedSetup<'a>,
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

/// A world with fewer bases than the three a hosted walk (the demo's, the bench's) visits.
#[derive(Debug, thiserror::Error)]
#[error("the {walk} walks over three bases; world `{world}` has {bases}")]
pub struct TooFewBases {
    pub walk: &'static str,
    pub world: String,
    pub bases: usize,
}

/// The one check that `world` has the three bases a hosted walk (`walk`) visits.
pub fn check_three_bases(world: &World, walk: &'static str) -> Result<(), HostError> {
    if world.bases.len() < 3 {
        return Err(HostError::TooFewBases(TooFewBases {
            walk,
            world: world.name.clone(),
            bases: world.bases.len(),
        }));
    }
    Ok(())
}

/// Why a hosted walk (the demo's, the bench's) did not start, go on or end cleanly.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    #[error(transparent)]
    TooFewBases(#[from] TooFewBases),
    /// A step's request could not be made (a base name too long for the wire).
    #[error(transparent)]
    Goal(#[from] inchworm_protocol::GoalRequestError),
    #[error(transparent)]
    Start(#[from] StartError),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error(transparent)]
    Stop(#[from] StopError),
}

/// The hosted station and a link to its daemon.
pub struct HostedStation {
    station: inchworm_hosting::HostedStation,
    link: DaemonLink,
    /// The arm and world the replay page is drawn with.
    model: ArmModel,
    world: World,
}

impl HostedStation {
    /// Starts both and waits until the daemon's loop runs.
    pub fn start(config: HostedConfig) -> Result<HostedStation, HostError> {
        let setup = config.setup;
        let mut spec = StationSpec::new(&config.instance, setup.model.clone(), setup.world.clone());
        spec.backend = HostedBackend::Simulator(setup.backend.to_string());
        spec.rate_hz = Some(setup.rate_hz);
        spec.wait = setup.wait;
        spec.rt = setup.rt;
        spec.out_dir = Some(config.out_dir);
        spec.ready_limit = READY_LIMIT;
        let station = inchworm_hosting::HostedStation::start(spec)?;
        let link = match DaemonLink::open(&config.instance) {
            Ok(link) => link,
            Err(e) => {
                station.stop()?;
                return Err(e.into());
            }
        };
        Ok(HostedStation {
            station,
            link,
            model: setup.model.clone(),
            world: setup.world.clone(),
        })
    }

    /// The link to the hosted daemon.
    pub fn link(&mut self) -> &mut DaemonLink {
        &mut self.link
    }

    /// Stops the daemon (it decelerates to a hold, writes its files), then the simulator,
    /// then writes the replay page from the daemon's files.
    pub fn stop(self) -> Result<HostedReport, HostError> {
        drop(self.link);
        let report = self.station.stop()?;
        let page = write_replay_page(&report.daemon.out_dir, &self.model, &self.world);
        Ok(HostedReport {
            daemon: report.daemon,
            page,
        })
    }
}
