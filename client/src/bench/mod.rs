//! `armctl bench`: latency benchmarks against baselines measured in the same run.
//!
//! Phases, one after another in this process (see each file):
//! 1. `baseline_loop`: a bare absolute-deadline sleep loop at the rate.
//! 2. `workload`: armd and armsim hosted here, walking base to base.
//! 3. `bare_pubsub`: bare iceoryx2 ping-pong with a setpoint-sized payload, beside the
//!    daemon's setpoint one-way and round trip, for each backend wait mode.
//! 4. `sweep`: missed-deadline rates of loop and bare loop per rate.
//!
//! Then `figures` (rows and ratios), `aims`, `report_table` / `report_json`, `plot`.
mod aims;
mod bare_pubsub;
mod baseline_loop;
mod error;
mod figures;
mod plot;
mod report;
mod report_json;
mod report_table;
mod sweep;
mod workload;

pub use error::BenchError;

use crate::hosted_station::{hosted_instance, HostedArgs, HostedSetup};
use bare_pubsub::BarePubSubRun;
use baseline_loop::BareLoopRun;
use clap::Args;
use figures::{Against, FigureSet};
use inchworm_daemon::records::histogram_files::write_histogram;
use inchworm_daemon::records::latency::Figure;
use inchworm_daemon::rt::rt_settings::RtRequest;
use inchworm_kinematics::{ArmModel, World};
use inchworm_sim::WaitMode;
use report::{BenchReport, WorkloadInfo};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use sweep::SweepPoint;
use workload::{WorkloadRun, WorkloadSpec};

/// The rate the "10 kHz sustained" aim is judged at (it must be one of --rates).
const TOP_RATE_HZ: f64 = 10_000.0;

/// Runs, one after another in this process: (1) a bare absolute-deadline sleep loop at
/// --rate (the baseline wake latency and missed deadlines); (2) armd and armsim (--backend)
/// hosted here, walking base to base (wake latency, tick compute, IK, missed deadlines);
/// (3) bare iceoryx2 ping-pong with a setpoint-sized payload beside the daemon's setpoint
/// one-way latency and round trip, with the backend blocking on an event and busy polling
/// (these runs take SECS/2 each); (4) a rate sweep over --rates (SECS/4 per side and rate).
/// Every run of the daemon lasts at least until its first step has succeeded (about 6 s
/// with the default arm and world), so that each has a Cartesian phase with IK per tick.
/// The backend's own time per setpoint (setpoint taken to feedback published) is reported
/// against the period for both runs (`backend_tick_event`, `backend_tick_poll`): with
/// `--backend physics` that is a rigid-body step, which costs several times more on a core
/// that slept since the last one.
/// Prints one table with ratios to the baselines, the sweep and the aims of issues 4, 7 and 20,
/// and writes
/// each histogram as .hlog (HdrHistogram log) and .hgrm (percentile distribution) plus
/// latency.svg into --out. The daemon runs' own telemetry goes to --out/runs/.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Seconds of phases 1 (bare loop) and 2 (daemon walking); phase 3's runs (bare iceoryx2
    /// ping-pong, daemon with a polling backend) take half, each sweep run a quarter; every
    /// daemon run lasts at least until its first step succeeded (about 6 s), so it has IK ticks.
    #[arg(long, default_value_t = 10.0, value_name = "SECS")]
    duration: f64,
    /// Control rate in Hz for phases 1 to 3.
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    rate: f64,
    /// Rates of the sweep, comma separated; 10000 must be among them to judge the 10 kHz aim.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1000,2000,5000,10000",
        value_name = "HZ,..."
    )]
    rates: Vec<f64>,
    /// Print one JSON object instead of the table (progress still goes to stderr).
    #[arg(long)]
    json: bool,
    /// Folder for the histograms, the plot and the daemon runs' telemetry.
    #[arg(long, default_value = "out/bench", value_name = "DIR")]
    out: PathBuf,
    /// The global --instance: prefix of every service [default: bench-<process id>].
    #[arg(skip)]
    pub instance: Option<String>,
    /// The arm, the world and the simulator the daemon drives in every phase.
    #[command(flatten)]
    hosted: HostedArgs,
    /// SCHED_FIFO priority of the loop threads (daemon loop, bare loop, bare pinger); 0: none.
    #[arg(long, default_value_t = 80, value_name = "N")]
    rt_priority: i32,
    /// Do not lock memory (mlockall).
    #[arg(long)]
    no_mlock: bool,
}

impl BenchArgs {
    fn validate(&self) -> Result<(), BenchError> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(BenchError::Duration(self.duration));
        }
        use inchworm_daemon::config::rate_bound::check_rate;
        check_rate("--rate", self.rate)?;
        for r in &self.rates {
            check_rate("--rates", *r)?;
        }
        if self.rates.is_empty() {
            return Err(BenchError::NoRates);
        }
        if !(0..=99).contains(&self.rt_priority) {
            return Err(BenchError::RtPriority(self.rt_priority));
        }
        Ok(())
    }

    fn rt(&self) -> RtRequest {
        RtRequest {
            fifo_priority: (self.rt_priority > 0).then_some(self.rt_priority),
            lock_memory: !self.no_mlock,
            ..RtRequest::default()
        }
    }
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

fn progress(line: &str) {
    eprintln!("bench: {line}");
}

/// Runs the benchmark; returns the process exit code.
pub fn run(args: &BenchArgs) -> Result<i32, BenchError> {
    args.validate()?;
    let (model, world) = args.hosted.setup.load()?;
    let instance = hosted_instance(&args.instance, "bench");
    std::fs::create_dir_all(&args.out).map_err(|source| BenchError::CreateOut {
        path: args.out.clone(),
        source,
    })?;
    let setup = RunSetup {
        model: &model,
        world: &world,
        backend: &args.hosted.backend.name,
        rt: args.rt(),
        runs_dir: args.out.join("runs"),
    };
    let measured = measure(args, &instance, &setup)?;
    let figures = figure_set(args.rate, &measured);
    let files = write_files(&args.out, &figures, Duration::from_secs_f64(args.duration))?;
    let report = bench_report(args, instance, measured, figures, files);
    if args.json {
        println!("{}", report_json::render(&report));
    } else {
        print!("{}", report_table::render(&report));
    }
    Ok(0)
}

/// What every daemon run of the bench shares: the arm, the world, the
/// backend, the real-time request, and the folder the runs write into.
struct RunSetup<'a> {
    model: &'a ArmModel,
    world: &'a World,
    backend: &'a str,
    rt: RtRequest,
    runs_dir: PathBuf,
}

impl RunSetup<'_> {
    /// The daemon run `label` on `instance` at `rate_hz` for `seconds`.
    fn spec<'s>(
        &'s self,
        instance: &'s str,
        label: &str,
        rate_hz: f64,
        wait: WaitMode,
        seconds: f64,
    ) -> WorkloadSpec<'s> {
        WorkloadSpec {
            instance,
            setup: HostedSetup {
                model: self.model,
                world: self.world,
                backend: self.backend,
                rate_hz,
                wait,
                rt: self.rt,
            },
            duration: secs(seconds),
            out_dir: self.runs_dir.join(label),
        }
    }
}

/// What the four phases measured; a daemon run with its length in seconds.
struct Measured {
    bare: BareLoopRun,
    event: (WorkloadRun, f64),
    bare_event: BarePubSubRun,
    bare_poll: BarePubSubRun,
    poll: (WorkloadRun, f64),
    points: Vec<SweepPoint>,
}

/// The four phases, one after another, each announced on stderr.
fn measure(args: &BenchArgs, instance: &str, setup: &RunSetup) -> Result<Measured, BenchError> {
    let d = args.duration;
    let rt = setup.rt;
    let started = Instant::now();

    progress(&format!("1/4 bare loop at {} Hz for {d} s", args.rate));
    let bare = baseline_loop::run(args.rate, secs(d), rt)?;

    progress(&format!(
        "2/4 control loop under the walk (backend waits by event) for {d} s"
    ));
    let event_instance = format!("{instance}-event");
    let s = setup.spec(&event_instance, "event", args.rate, WaitMode::Event, d);
    let event = timed(|| workload::run(&s))?;

    progress(&format!(
        "3/4 bare iceoryx2 ping-pong (event, poll) and the loop with a polling backend, {} s each",
        d / 2.0
    ));
    let bare_event = bare_pubsub::run(
        &format!("{instance}-bare-event"),
        WaitMode::Event,
        args.rate,
        secs(d / 2.0),
        rt,
    )?;
    let bare_poll = bare_pubsub::run(
        &format!("{instance}-bare-poll"),
        WaitMode::Poll,
        args.rate,
        secs(d / 2.0),
        rt,
    )?;
    let poll_instance = format!("{instance}-poll");
    let s = setup.spec(&poll_instance, "poll", args.rate, WaitMode::Poll, d / 2.0);
    let poll = timed(|| workload::run(&s))?;

    let points = rate_sweep(args, instance, setup)?;
    progress(&format!("done in {:.1} s", started.elapsed().as_secs_f64()));
    Ok(Measured {
        bare,
        event,
        bare_event,
        bare_poll,
        poll,
        points,
    })
}

/// Phase 4: loop and bare loop at each of --rates, a quarter of --duration each.
fn rate_sweep(
    args: &BenchArgs,
    instance: &str,
    setup: &RunSetup,
) -> Result<Vec<SweepPoint>, BenchError> {
    let d = args.duration;
    progress(&format!(
        "4/4 rate sweep over {:?} Hz, {} s per side and rate",
        args.rates,
        d / 4.0
    ));
    let sweep_instances: Vec<String> = args
        .rates
        .iter()
        .enumerate()
        .map(|(n, _)| format!("{instance}-sweep{n}"))
        .collect();
    sweep::run(
        &args.rates,
        secs(d / 4.0),
        setup.rt,
        |rate, n| {
            setup.spec(
                &sweep_instances[n],
                &format!("sweep-{rate:.0}"),
                rate,
                WaitMode::Event,
                d / 4.0,
            )
        },
        |p| {
            progress(&format!(
                "  {:.0} Hz: loop missed {} of {}, bare missed {} of {}",
                p.rate_hz,
                p.loop_missed,
                p.loop_ticks + p.loop_missed,
                p.baseline_missed,
                p.baseline_ticks + p.baseline_missed
            ))
        },
    )
}

/// Every figure row: the loop's against the bare loop or the period, the
/// backend's against the period, the transport's against bare iceoryx2.
fn figure_set(rate_hz: f64, m: &Measured) -> FigureSet {
    let period_us = 1e6 / rate_hz;
    let mut figures = FigureSet::default();
    loop_figures(&mut figures, period_us, m);
    for (name, daemon) in [
        ("backend_tick_event", &m.event.0),
        ("backend_tick_poll", &m.poll.0),
    ] {
        figures.measured(
            name,
            "backend: setpoint taken to feedback published",
            daemon.histograms.get(Figure::BackendTick),
            Against::Period { period_us },
        );
    }
    transport_figures(&mut figures, m);
    figures
}

/// The control loop's rows (wake latency against the bare loop; tick
/// compute, publish, notify, telemetry hand-off and IK against the period).
fn loop_figures(figures: &mut FigureSet, period_us: f64, m: &Measured) {
    let event = &m.event.0;
    figures.baseline(
        "bare_wake_latency",
        "bare sleep loop: wake minus deadline",
        &m.bare.wake_latency,
    );
    figures.measured(
        "wake_latency",
        "control loop: wake minus deadline",
        event.histograms.get(Figure::WakeLatency),
        Against::Row("bare_wake_latency".into()),
    );
    for (name, what, figure) in [
        (
            "tick_compute",
            "control loop: wake to setpoint ready",
            Figure::TickCompute,
        ),
        (
            "publish",
            "control loop: loan, write, send",
            Figure::Publish,
        ),
        ("notify", "control loop: notify the backend", Figure::Notify),
        (
            "telemetry_handoff",
            "control loop: telemetry, snapshot queued",
            Figure::TelemetryHandoff,
        ),
    ] {
        figures.measured(
            name,
            what,
            event.histograms.get(figure),
            Against::Period { period_us },
        );
    }
    figures.measured(
        "ik",
        "one inverse-kinematics call",
        event.histograms.get(Figure::Ik),
        Against::Period { period_us },
    );
}

/// Setpoint one-way and round trip, for each wait mode, against bare iceoryx2.
fn transport_figures(figures: &mut FigureSet, m: &Measured) {
    for (mode, bare_run, daemon) in [
        ("event", &m.bare_event, &m.event.0),
        ("poll", &m.bare_poll, &m.poll.0),
    ] {
        let bare_one_way = format!("bare_one_way_{mode}");
        let bare_round_trip = format!("bare_round_trip_{mode}");
        figures.baseline(
            &bare_one_way,
            "bare iceoryx2: ping stamped to ping taken",
            &bare_run.one_way,
        );
        figures.measured(
            &format!("setpoint_one_way_{mode}"),
            "setpoint sent by armd to taken by armsim",
            daemon.histograms.get(Figure::SetpointOneWay),
            Against::Row(bare_one_way),
        );
        figures.baseline(
            &bare_round_trip,
            "bare iceoryx2: ping stamped to answer seen",
            &bare_run.round_trip,
        );
        figures.measured(
            &format!("round_trip_{mode}"),
            "setpoint sent to its feedback seen by armd",
            daemon.histograms.get(Figure::RoundTrip),
            Against::Row(bare_round_trip),
        );
    }
}

/// The report: the figures, the aims judged on them, the runs and the files.
fn bench_report(
    args: &BenchArgs,
    instance: String,
    m: Measured,
    figures: FigureSet,
    files: Vec<PathBuf>,
) -> BenchReport {
    let aims = aims::judge(&figures, &m.points, TOP_RATE_HZ);
    let (event, event_s) = &m.event;
    let (poll, poll_s) = &m.poll;
    let info = |mode: &'static str, w: &WorkloadRun, seconds: f64| WorkloadInfo {
        wait_mode: mode,
        walk: w.walk.name(),
        steps_succeeded: w.steps_succeeded,
        restarts: w.restarts,
        duration_s: seconds,
        deadlines: w.deadlines,
    };
    BenchReport {
        instance,
        backend: args.hosted.backend.name.clone(),
        rate_hz: args.rate,
        duration_s: args.duration,
        realtime: format!(
            "loop threads: {}; bare loop: {}",
            event.realtime, m.bare.realtime
        ),
        figures,
        baseline_deadlines: m.bare.deadlines,
        workloads: vec![info("event", event, *event_s), info("poll", poll, *poll_s)],
        sweep_duration_s: args.duration / 4.0,
        highest_rate_within: sweep::highest_rate_within(&m.points),
        sweep: m.points,
        aims,
        out_dir: args.out.clone(),
        files,
    }
}

fn timed(
    f: impl FnOnce() -> Result<WorkloadRun, BenchError>,
) -> Result<(WorkloadRun, f64), BenchError> {
    let start = Instant::now();
    let run = f()?;
    Ok((run, start.elapsed().as_secs_f64()))
}

fn write_files(
    out: &Path,
    figures: &FigureSet,
    span: Duration,
) -> Result<Vec<PathBuf>, BenchError> {
    let mut files = Vec::new();
    for row in &figures.rows {
        let written = write_histogram(out, &row.name, &row.histogram, span).map_err(|source| {
            BenchError::Histogram {
                name: row.name.clone(),
                out: out.to_path_buf(),
                source,
            }
        })?;
        files.extend(written);
    }
    let get = |name: &str| figures.get(name).map(|r| &r.histogram);
    let panel = |title, names: &[&'static str]| plot::Panel {
        title,
        curves: names
            .iter()
            .filter_map(|n| get(n).map(|h| (*n, h)))
            .collect(),
    };
    let svg = out.join("latency.svg");
    plot::write_svg(
        &svg,
        &[
            panel(
                "wake latency: bare loop vs control loop",
                &["bare_wake_latency", "wake_latency"],
            ),
            panel(
                "one-way: bare iceoryx2 vs setpoint",
                &[
                    "bare_one_way_event",
                    "setpoint_one_way_event",
                    "bare_one_way_poll",
                    "setpoint_one_way_poll",
                ],
            ),
        ],
    )?;
    files.push(svg);
    Ok(files)
}
