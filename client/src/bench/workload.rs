//! Phases 2 and 3 (and the sweep): the daemon and the simulator (`--backend`)
//! hosted in this process, talking over iceoryx2, walking base to base for the
//! whole run. With the default world's bases A, B, C (start: support on A),
//! the free end steps to B, C, A, B, ... If a step is rejected (for example
//! out of reach), the station is restarted and the two-step demo walk
//! (A to B to C) is repeated instead; the report says which workload ran.
use super::baseline_loop::{latency_histogram, DeadlineCount};
use super::error::BenchError;
use crate::daemon_link::LinkError;
use crate::hosted_station::{
    check_three_bases, HostError, HostedConfig, HostedSetup, HostedStation,
};
use hdrhistogram::Histogram;
use inchworm_daemon::records::latency::{Figure, LatencyHistograms};
use inchworm_daemon::DaemonReport;
use inchworm_kinematics::World;
use inchworm_protocol::{Command, OutcomeCode};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Longest wait for the first step, which every run finishes whatever its duration.
const FIRST_STEP_LIMIT: Duration = Duration::from_secs(120);

/// Which walk the run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WalkKind {
    /// Base to base without a restart: B, C, A, B, ...
    BaseToBase,
    /// A step was rejected: the two-step demo walk, repeated on a fresh station.
    RepeatedDemoWalk,
}

impl WalkKind {
    pub fn name(self) -> &'static str {
        match self {
            WalkKind::BaseToBase => "base-to-base",
            WalkKind::RepeatedDemoWalk => "repeated-demo-walk",
        }
    }
}

/// One workload run to do.
pub struct WorkloadSpec<'a> {
    /// The instance the run's stations are named after (`<instance>-s<n>`).
    pub instance: &'a str,
    pub setup: HostedSetup<'a>,
    pub duration: Duration,
    /// Where the daemon writes its own telemetry and histograms.
    pub out_dir: PathBuf,
}

/// What the daemon measured over the run (summed over restarts).
pub struct WorkloadRun {
    pub histograms: FigureHistograms,
    pub deadlines: DeadlineCount,
    pub walk: WalkKind,
    pub steps_succeeded: u32,
    /// Stations started after the first (only for [`WalkKind::RepeatedDemoWalk`]).
    pub restarts: u32,
    /// The loop thread's real-time settings, as one line.
    pub realtime: String,
}

/// The daemon's histograms, one per [`Figure`], summed over the runs of one workload.
pub struct FigureHistograms {
    histograms: Vec<Histogram<u64>>,
}

impl FigureHistograms {
    fn new() -> FigureHistograms {
        FigureHistograms {
            histograms: Figure::ALL.iter().map(|_| latency_histogram()).collect(),
        }
    }

    pub fn get(&self, figure: Figure) -> &Histogram<u64> {
        let i = Figure::ALL
            .iter()
            .position(|f| *f == figure)
            .expect("every figure is in Figure::ALL");
        &self.histograms[i]
    }

    fn add(&mut self, from: &LatencyHistograms) -> Result<(), BenchError> {
        for (h, figure) in self.histograms.iter_mut().zip(Figure::ALL) {
            h.add(from.get(figure))
                .map_err(|source| BenchError::Merge {
                    figure: figure.name(),
                    source,
                })?;
        }
        Ok(())
    }
}

/// Sums what the runs of one workload measured.
struct Tally {
    histograms: FigureHistograms,
    deadlines: DeadlineCount,
    realtime: String,
}

impl Tally {
    fn add(&mut self, report: &DaemonReport) -> Result<(), BenchError> {
        self.histograms.add(&report.loop_report.histograms)?;
        self.deadlines.ticks += report.loop_report.counters.ticks;
        self.deadlines.missed += report.loop_report.counters.missed_deadlines;
        self.realtime = report.loop_report.rt.line();
        Ok(())
    }
}

/// Runs the walking workload for `spec.duration`, but at least until the first step has
/// succeeded (plus start-up and the final hold).
pub fn run(spec: &WorkloadSpec) -> Result<WorkloadRun, BenchError> {
    check_three_bases(spec.setup.world, "bench")?;
    let mut tally = Tally {
        histograms: FigureHistograms::new(),
        deadlines: DeadlineCount::default(),
        realtime: String::new(),
    };
    let mut station_no = 0u32;
    let open_station = |n: u32| {
        let instance = format!("{}-s{n}", spec.instance);
        let out_dir = if n == 0 {
            spec.out_dir.clone()
        } else {
            spec.out_dir.join(format!("restart-{n}"))
        };
        HostedStation::start(HostedConfig {
            instance,
            setup: spec.setup,
            out_dir: inchworm_daemon::OutDir::Exactly(out_dir),
        })
    };
    let mut station = open_station(station_no)?;
    let deadline = Instant::now() + spec.duration;
    let mut walk = WalkKind::BaseToBase;
    let mut steps_succeeded = 0u32;
    let mut step_no = 0usize;
    let result = loop {
        // Every run finishes at least one whole step, so that even a short run has a
        // Cartesian approach (IK per tick): the walk's first step starts with a long
        // joint-space transfer.
        let step_deadline = if steps_succeeded == 0 {
            deadline.max(Instant::now() + FIRST_STEP_LIMIT)
        } else {
            deadline
        };
        match drive_one_step(&mut station, spec.setup.world, walk, step_no, step_deadline) {
            Ok(StepOutcome::Succeeded) => {
                steps_succeeded += 1;
                step_no += 1;
                let demo_walk_done = walk == WalkKind::RepeatedDemoWalk && step_no == 2;
                if demo_walk_done && Instant::now() < deadline {
                    tally.add(&station.stop()?.daemon)?;
                    station_no += 1;
                    station = open_station(station_no)?;
                    step_no = 0;
                }
            }
            Ok(StepOutcome::TimeUp) => break Ok(()),
            Ok(StepOutcome::Refused { base, reason }) if walk == WalkKind::RepeatedDemoWalk => {
                break Err(BenchError::FallbackStep { base, reason });
            }
            Ok(StepOutcome::Refused { .. }) => {
                walk = WalkKind::RepeatedDemoWalk;
                tally.add(&station.stop()?.daemon)?;
                station_no += 1;
                station = open_station(station_no)?;
                step_no = 0;
            }
            Err(e) => break Err(e),
        }
    };
    let last = station.stop();
    result?;
    tally.add(&last?.daemon)?;
    Ok(WorkloadRun {
        histograms: tally.histograms,
        deadlines: tally.deadlines,
        walk,
        steps_succeeded,
        restarts: station_no,
        realtime: tally.realtime,
    })
}

enum StepOutcome {
    Succeeded,
    TimeUp,
    Refused { base: String, reason: String },
}

fn drive_one_step(
    station: &mut HostedStation,
    world: &World,
    walk: WalkKind,
    step_no: usize,
    deadline: Instant,
) -> Result<StepOutcome, BenchError> {
    let index = match walk {
        WalkKind::BaseToBase => [1, 2, 0][step_no % 3],
        WalkKind::RepeatedDemoWalk => [1, 2][step_no % 2],
    };
    let base = &world.bases[index].name;
    let link = station.link();
    if Instant::now() >= deadline {
        return Ok(StepOutcome::TimeUp);
    }
    let step = Command::step(base).map_err(HostError::from)?;
    let response = link.call(&step, Duration::from_secs(5))?;
    if !response.is_accepted() {
        return Ok(StepOutcome::Refused {
            base: base.clone(),
            reason: response.reason.as_str().to_string(),
        });
    }
    let remaining = deadline.saturating_duration_since(Instant::now());
    match link.wait_for_goal(response.goal_id, remaining, |_| {}) {
        Ok(r) if r.outcome == OutcomeCode::Succeeded => Ok(StepOutcome::Succeeded),
        Ok(r) => Ok(StepOutcome::Refused {
            base: base.clone(),
            reason: format!("{}: {}", r.outcome.name(), r.reason),
        }),
        Err(LinkError::Timeout { .. }) => Ok(StepOutcome::TimeUp),
        Err(e) => Err(e.into()),
    }
}
