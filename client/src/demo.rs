//! `armctl demo`: armd and a simulator (`--backend`, kinematic by default)
//! hosted in this process (still talking over iceoryx2), walking from the
//! first base to the second, then to the third; the summary ends with the
//! tracking error read back from the telemetry (`tracking_report.rs`).
use crate::daemon_link::{DaemonLink, LinkError};
use crate::hosted_station::{
    check_three_bases, hosted_instance, HostError, HostedArgs, HostedConfig, HostedSetup,
    HostedStation,
};
use crate::tracking_report::{self, TrackingReport};
use clap::Args;
use inchworm_daemon::rt::rt_settings::RtRequest;
use inchworm_daemon::DaemonSummary;
use inchworm_kinematics::World;
use inchworm_protocol::{AbortCause, Command, OutcomeCode, PhaseCode, Status};
use inchworm_sim::WaitMode;
use serde_json::json;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The global --instance [default: demo-<process id>, so a demo never meets a running daemon].
    #[arg(skip)]
    pub instance: Option<String>,
    #[command(flatten)]
    hosted: HostedArgs,
    /// Control rate in Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Folder under which each demo writes a run folder of its own (named by its start time,
    /// `latest` links the newest) with telemetry.csv, the histograms, summary.json and
    /// walk.html; an earlier run's files are never written over.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Print one JSON object at the end instead of text.
    #[arg(long)]
    json: bool,
}

struct StepRecord {
    base: String,
    axis: [f64; 3],
    outcome: OutcomeCode,
    cause: AbortCause,
    reason: String,
    duration_s: f64,
}

/// Why the demo did not walk (a walk that ran and failed is exit 1, not an error).
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error(transparent)]
    Setup(#[from] inchworm_cli_args::SetupLoadError),
    #[error(transparent)]
    Home(#[from] inchworm_kinematics::bounds::HomeOutsideLimits),
    #[error(transparent)]
    Rate(#[from] inchworm_daemon::config::rate_bound::RateOutOfBounds),
    #[error(transparent)]
    Host(#[from] HostError),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

pub fn run(args: &DemoArgs) -> Result<i32, DemoError> {
    let (model, world) = args.hosted.setup.load()?;
    inchworm_kinematics::bounds::check_home(&world, &model)?;
    inchworm_daemon::config::rate_bound::check_rate("--rate", args.rate)?;
    check_three_bases(&world, "demo")?;
    let instance = hosted_instance(&args.instance, "demo");
    let say = |line: String| {
        if !args.json {
            println!("{line}");
        }
    };
    say(format!(
        "demo: arm `{}` (span {:.3} m), world `{}`, backend {}, {} Hz, instance {instance}",
        model.name,
        model.span(),
        world.name,
        args.hosted.backend.name,
        args.rate
    ));

    let mut station = HostedStation::start(HostedConfig {
        instance: instance.clone(),
        setup: HostedSetup {
            model: &model,
            world: &world,
            backend: &args.hosted.backend.name,
            rate_hz: args.rate,
            wait: WaitMode::Event,
            rt: RtRequest::default(),
        },
        out_dir: inchworm_daemon::OutDir::NewRunUnder(args.out.clone()),
    })?;
    let walk = walk_two_steps(station.link(), &world, &say);
    let hosted = station.stop()?;
    let report = &hosted.daemon;
    let (steps, final_status) = walk?;

    let ok = steps.len() == 2 && steps.iter().all(|s| s.outcome == OutcomeCode::Succeeded);
    let page = crate::replay::page_line(&hosted.page);
    let run_dir = &report.out_dir;
    let tracking = tracking_report::read(&run_dir.join("telemetry.csv"), &world);
    if args.json {
        let mut json = summary_json(&steps, &final_status, &report.summary, run_dir, ok);
        json["walk_html"] = page.path.map_or(serde_json::Value::Null, |p| p.into());
        json["tracking"] = match &tracking {
            Ok(t) => serde_json::to_value(t)?,
            Err(e) => json!({ "error": e.to_string() }),
        };
        println!("{json}");
    } else {
        print_summary(&steps, &final_status, &report.summary, run_dir, ok);
        match &tracking {
            Ok(t) => print_tracking(t),
            Err(e) => println!("  tracking error not measured: {e}"),
        }
        println!("{}", page.line);
    }
    Ok(if ok && page.written { 0 } else { 1 })
}

type Walk = Result<(Vec<StepRecord>, Option<Status>), DemoError>;

fn walk_two_steps(link: &mut DaemonLink, world: &World, say: &dyn Fn(String)) -> Walk {
    let mut steps = Vec::new();
    let mut final_status = None;
    for (n, base) in world.bases[1..3].iter().enumerate() {
        say(format!(
            "step {}: end {} to {} (axis [{:.2}, {:.2}, {:.2}])",
            n + 1,
            if n == 0 { 1 } else { 0 },
            base.name,
            base.axis.x,
            base.axis.y,
            base.axis.z
        ));
        let step = Command::step(&base.name).map_err(HostError::from)?;
        let response = link.call(&step, Duration::from_secs(5))?;
        let axis = [base.axis.x, base.axis.y, base.axis.z];
        if !response.is_accepted() {
            say(format!("  rejected: {}", response.reason));
            steps.push(StepRecord {
                base: base.name.clone(),
                axis,
                outcome: OutcomeCode::Rejected,
                cause: response.cause().unwrap_or(AbortCause::None),
                reason: response.reason.as_str().to_string(),
                duration_s: 0.0,
            });
            break;
        }
        let started = Instant::now();
        let mut phase = None;
        let result = link.wait_for_goal(response.goal_id, Duration::from_secs(120), |s| {
            let Ok(p) = s.phase() else { return };
            if s.goal_active != 0 && phase != Some(p) && p != PhaseCode::Idle {
                phase = Some(p);
                say(format!(
                    "  {:>6.2} s  {}",
                    started.elapsed().as_secs_f64(),
                    p.name()
                ));
            }
        })?;
        say(format!(
            "  {:>6.2} s  {}{}",
            result.duration_s,
            result.outcome.name(),
            if result.reason.is_empty() {
                String::new()
            } else {
                format!(": {}", result.reason)
            }
        ));
        final_status = Some(result.final_status);
        let failed = result.outcome != OutcomeCode::Succeeded;
        steps.push(StepRecord {
            base: base.name.clone(),
            axis,
            outcome: result.outcome,
            cause: result.cause,
            reason: result.reason,
            duration_s: result.duration_s,
        });
        if failed {
            break;
        }
    }
    Ok((steps, final_status))
}

fn latch_state(s: &Option<Status>) -> serde_json::Value {
    match s {
        Some(s) => json!({
            "support_end": s.support_end,
            "latched": [s.latched[0] != 0, s.latched[1] != 0],
            "latched_base": [s.latched_base_names[0].as_str(), s.latched_base_names[1].as_str()],
        }),
        None => serde_json::Value::Null,
    }
}

fn summary_json(
    steps: &[StepRecord],
    status: &Option<Status>,
    summary: &DaemonSummary,
    out: &std::path::Path,
    ok: bool,
) -> serde_json::Value {
    let latency: serde_json::Map<String, serde_json::Value> = summary
        .latency_us
        .iter()
        .map(|(name, s)| {
            (name.clone(), json!({"count": s.count, "p50_us": s.p50_us, "p90_us": s.p90_us, "p99_us": s.p99_us, "p999_us": s.p999_us, "max_us": s.max_us}))
        })
        .collect();
    json!({
        "succeeded": ok,
        "steps": steps.iter().map(|s| json!({"base": s.base, "axis": s.axis, "outcome": s.outcome.name(), "cause": s.cause.name(), "reason": s.reason, "duration_s": s.duration_s})).collect::<Vec<_>>(),
        "final": latch_state(status),
        "latency": latency,
        "ticks": summary.counters.ticks,
        "missed_deadlines": summary.counters.missed_deadlines,
        "telemetry_rows": summary.telemetry_rows,
        "telemetry_dropped": summary.counters.telemetry_dropped,
        "realtime": summary.realtime,
        "out_dir": out.display().to_string(),
    })
}

fn print_summary(
    steps: &[StepRecord],
    status: &Option<Status>,
    summary: &DaemonSummary,
    out: &std::path::Path,
    ok: bool,
) {
    println!(
        "\nsummary: {}",
        if ok { "walk succeeded" } else { "walk FAILED" }
    );
    for (i, s) in steps.iter().enumerate() {
        println!(
            "  step {}: {:<10} axis [{:5.2} {:5.2} {:5.2}]  {:<9} {:6.2} s {}",
            i + 1,
            s.base,
            s.axis[0],
            s.axis[1],
            s.axis[2],
            s.outcome.name(),
            s.duration_s,
            s.reason
        );
    }
    if let Some(s) = status {
        let end = |e: usize| {
            if s.latched[e] != 0 {
                s.latched_base_names[e].as_str().to_string()
            } else {
                "free".to_string()
            }
        };
        println!(
            "  final: support end {}; end 0 {}; end 1 {}",
            s.support_end,
            end(0),
            end(1)
        );
    }
    println!(
        "  {} ticks, {} missed deadlines; {}",
        summary.counters.ticks, summary.counters.missed_deadlines, summary.realtime
    );
    println!("  latency (us)           p50        p99        max      count");
    for (name, s) in &summary.latency_us {
        println!(
            "  {name:<17} {:>9.1}  {:>9.1}  {:>9.1}  {:>9}",
            s.p50_us, s.p99_us, s.max_us, s.count
        );
    }
    println!(
        "  telemetry ({} rows, {} dropped) and histograms in {}",
        summary.telemetry_rows,
        summary.counters.telemetry_dropped,
        out.display()
    );
}

fn print_tracking(t: &TrackingReport) {
    println!("  tracking error           p50        p90        p99        max");
    for (j, p) in t.joint_rad.iter().enumerate() {
        println!(
            "  joint {} (mrad)   {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
            j + 1,
            p.p50 * 1e3,
            p.p90 * 1e3,
            p.p99 * 1e3,
            p.max * 1e3
        );
    }
    let (pos, ang) = (&t.capture_position_m, &t.capture_angle_rad);
    println!(
        "  capture (mm)      {:>10.3} {:>10.3} {:>10.3} {:>10.3}   over {} captures",
        pos.p50 * 1e3,
        pos.p90 * 1e3,
        pos.p99 * 1e3,
        pos.max * 1e3,
        pos.count
    );
    println!(
        "  capture (mrad)    {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
        ang.p50 * 1e3,
        ang.p90 * 1e3,
        ang.p99 * 1e3,
        ang.max * 1e3
    );
}
