//! `armctl status`, `step`, `walk`, `stop`: talking to a running daemon.
use crate::daemon_link::{DaemonLink, GoalResult, LinkError};
use crate::ground_link::RemoteTarget;
use crate::status_view;
use clap::Args;
use inchworm_protocol::{
    goal_call_timeout, AbortCause, Command, CommandResponse, DaemonFault, EmergencyStopState,
    OutcomeCode, PhaseCode, Status, CALL_TIMEOUT,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::time::Duration;

#[derive(Debug, Args)]
pub struct Connection {
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    /// The global --connect: armgw on the arm's host (set by `main`).
    #[arg(skip)]
    pub remote: Option<RemoteTarget>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct GoalArgs {
    #[command(flatten)]
    pub connection: Connection,
    /// Return as soon as the daemon accepts or rejects the goal.
    #[arg(long)]
    pub no_wait: bool,
    /// Give up waiting for the outcome after this many seconds (more than 0, at
    /// most 86400); the goal goes on in the daemon either way.
    #[arg(long, default_value_t = 300.0, value_parser = timeout_seconds, allow_hyphen_values = true)]
    pub timeout: f64,
}

/// Longest `--timeout`: a day.
const TIMEOUT_MAX_S: f64 = 86_400.0;

/// A `--timeout` that is not a wait armctl takes.
#[derive(Debug, thiserror::Error)]
enum TimeoutError {
    #[error("`{text}` is not a number of seconds: {source}")]
    NotANumber {
        text: String,
        #[source]
        source: std::num::ParseFloatError,
    },
    #[error("{text} s is outside (0, {TIMEOUT_MAX_S}] s: the wait for a goal's outcome must be positive")]
    OutOfRange { text: String },
}

fn timeout_seconds(text: &str) -> Result<f64, TimeoutError> {
    let s: f64 = text.parse().map_err(|source| TimeoutError::NotANumber {
        text: text.to_string(),
        source,
    })?;
    if !(s > 0.0 && s <= TIMEOUT_MAX_S) {
        return Err(TimeoutError::OutOfRange {
            text: text.to_string(),
        });
    }
    Ok(s)
}

/// A status older than this is shown as stale, never as the arm now (the daemon
/// publishes every 10 ms, armgw at least every 100 ms).
pub const STALE_AFTER: Duration = Duration::from_secs(1);

/// What a status of `age` (more than [`STALE_AFTER`]) is, for a person.
pub fn stale_text(age: Duration) -> String {
    format!(
        "this status is {:.1} s old (more than {:.0} s): the daemon or the link to armgw is silent or late; it is not the arm now",
        age.as_secs_f64(),
        STALE_AFTER.as_secs_f64()
    )
}

impl Connection {
    pub(crate) fn link(&self) -> Result<DaemonLink, LinkError> {
        DaemonLink::connect(&self.instance, self.remote.as_ref())
    }
}

pub fn status(c: &Connection) -> Result<i32, LinkError> {
    let mut link = c.link()?;
    if !link.daemon_present()? {
        return Err(LinkError::NoDaemon {
            instance: c.instance.clone(),
        });
    }
    let s = link.status(STATUS_WAIT)?;
    let age = link.status_age();
    let stale = age.filter(|a| *a > STALE_AFTER);
    if c.json {
        let mut json = status_view::to_json(&s);
        if let (Some(age), Some(fields)) = (age, json.as_object_mut()) {
            fields.insert("age_s".into(), serde_json::json!(age.as_secs_f64()));
            fields.insert("stale".into(), serde_json::json!(stale.is_some()));
        }
        println!("{json}");
    } else {
        if let Some(age) = stale {
            println!("STALE: {}", stale_text(age));
        }
        println!("{}", status_view::to_text(link.instance(), &s));
    }
    Ok(0)
}

pub fn stop(c: &Connection) -> Result<i32, LinkError> {
    let link = c.link()?;
    let r = link.call(&Command::stop(), CALL_TIMEOUT)?;
    if c.json {
        print_answer_json(&r, serde_json::json!({}));
    } else if r.is_accepted() {
        println!("stop sent: the arm decelerates to a hold");
    } else {
        println!("stop refused: {}", r.reason);
    }
    Ok(if r.is_accepted() { 0 } else { 1 })
}

#[derive(Debug, Args)]
pub struct EstopArgs {
    #[command(flatten)]
    pub connection: Connection,
    /// Release the emergency stop (the brakes stay on until `armctl reset`).
    #[arg(long)]
    pub release: bool,
}

/// An answer to `stop`, `estop` or `reset` as `--json` prints it: whether it was
/// accepted, the daemon's reason, and the command's own fields `more` (an object).
fn print_answer_json(r: &CommandResponse, more: serde_json::Value) {
    let mut answer = serde_json::json!({
        "accepted": r.is_accepted(),
        "reason": r.reason.as_str(),
    });
    if let (Some(answer), serde_json::Value::Object(more)) = (answer.as_object_mut(), more) {
        answer.extend(more);
    }
    println!("{answer}");
}

/// How long `estop` waits for the brakes once the daemon has the stop.
const ESTOP_BRAKE_WAIT: Duration = Duration::from_secs(10);

/// `armctl estop`: the daemon stops the arm at the joints' acceleration limits, then
/// brakes; waits until the brakes are on (exit 0) or says they are not. `--release`:
/// lets the stop be reset.
pub fn estop(args: &EstopArgs) -> Result<i32, LinkError> {
    let c = &args.connection;
    let mut link = c.link()?;
    let cmd = if args.release {
        Command::emergency_stop_release()
    } else {
        Command::emergency_stop()
    };
    let r = link.call(&cmd, CALL_TIMEOUT)?;
    let mut braked = None;
    if r.is_accepted() && !args.release {
        let (held, _) = status_within(&mut link, ESTOP_BRAKE_WAIT, |s| {
            s.estop() == Ok(EmergencyStopState::Braked) && s.brakes_engaged != 0
        })?;
        braked = Some(held);
    }
    if c.json {
        print_answer_json(&r, serde_json::json!({ "brakes_engaged": braked }));
    } else if !r.is_accepted() {
        println!(
            "{} refused: {}",
            if args.release {
                "release"
            } else {
                "emergency stop"
            },
            r.reason
        );
    } else if args.release {
        println!(
            "emergency stop released: `armctl reset` releases the brakes and takes goals again"
        );
    } else if braked == Some(true) {
        println!("emergency stop: the arm is at rest and braked; goals are refused until `armctl estop --release` and `armctl reset`");
    } else {
        println!(
            "emergency stop sent, but the brakes were not reported engaged within {:.0} s",
            ESTOP_BRAKE_WAIT.as_secs_f64()
        );
    }
    Ok(if r.is_accepted() && braked != Some(false) {
        0
    } else {
        1
    })
}

pub fn reset(c: &Connection) -> Result<i32, LinkError> {
    let mut link = c.link()?;
    // The daemon accepts a reset with nothing to clear: tell that case apart.
    let before = link.status(STATUS_WAIT)?;
    let had_fault = !matches!(before.fault(), Ok(DaemonFault::None));
    let r = link.call(&Command::reset(), CALL_TIMEOUT)?;
    if before.estop() != Ok(EmergencyStopState::Clear) {
        return estop_reset(c, &mut link, r);
    }
    // A backend's own fault went to the backend: see whether it cleared.
    let to_backend = r.is_accepted() && !r.reason.is_empty();
    let standing = if r.is_accepted() && had_fault {
        fault_after_reset(&mut link)?
    } else {
        None
    };
    let cleared = r.is_accepted() && standing.is_none();
    if c.json {
        print_answer_json(
            &r,
            serde_json::json!({ "had_fault": had_fault, "fault_standing": standing }),
        );
    } else if !r.is_accepted() {
        println!("reset refused: {}", r.reason);
    } else if !had_fault {
        println!("reset: there was no fault; nothing to clear");
    } else if let Some(fault) = &standing {
        println!(
            "reset {}, but the fault stands after {:.0} s: {fault}",
            if to_backend {
                r.reason.as_str()
            } else {
                "sent"
            },
            RESET_WAIT.as_secs_f64()
        );
    } else if to_backend {
        println!(
            "reset {}: the fault is cleared; the arm holds where it is",
            r.reason
        );
    } else {
        println!("reset: the fault is cleared (its cause is gone); the arm holds where it is");
    }
    Ok(if cleared { 0 } else { 1 })
}

/// `reset` after an emergency stop's release: waits until the stop is clear and the
/// brakes are off.
fn estop_reset(
    c: &Connection,
    link: &mut DaemonLink,
    r: CommandResponse,
) -> Result<i32, LinkError> {
    let mut cleared = false;
    if r.is_accepted() {
        (cleared, _) = status_within(link, RESET_WAIT, |s| {
            s.estop() == Ok(EmergencyStopState::Clear) && s.brakes_engaged == 0
        })?;
    }
    if c.json {
        print_answer_json(&r, serde_json::json!({ "estop_cleared": cleared }));
    } else if !r.is_accepted() {
        println!("reset refused: {}", r.reason);
    } else if cleared {
        println!("reset: the emergency stop is cleared and the brakes are off; the arm holds where it is");
    } else {
        println!(
            "reset sent, but the brakes were still reported on after {:.0} s",
            RESET_WAIT.as_secs_f64()
        );
    }
    Ok(if cleared { 0 } else { 1 })
}

/// How long `reset` watches the status for a backend's fault to clear.
const RESET_WAIT: Duration = Duration::from_secs(2);

/// The fault still standing `RESET_WAIT` after a reset went to the backend, if any.
fn fault_after_reset(link: &mut DaemonLink) -> Result<Option<String>, LinkError> {
    let (cleared, s) = status_within(link, RESET_WAIT, |s| s.fault() == Ok(DaemonFault::None))?;
    if cleared {
        return Ok(None);
    }
    let kind = s
        .fault()
        .map_or_else(|e| e.to_string(), |k| k.name().to_string());
    Ok(Some(format!("{kind}: {}", s.fault_detail)))
}

/// Reads the daemon's status until `done` holds or `limit` has passed: whether it held,
/// and the last status read.
fn status_within(
    link: &mut DaemonLink,
    limit: Duration,
    done: impl Fn(&Status) -> bool,
) -> Result<(bool, Status), LinkError> {
    let start = std::time::Instant::now();
    loop {
        let s = link.status(STATUS_WAIT)?;
        if done(&s) {
            return Ok((true, s));
        }
        if start.elapsed() >= limit {
            return Ok((false, s));
        }
        std::thread::sleep(STATUS_POLL);
    }
}

/// How long one status read may wait.
const STATUS_WAIT: Duration = Duration::from_secs(2);
/// How often [`status_within`] reads the status.
const STATUS_POLL: Duration = Duration::from_millis(10);

pub fn step(args: &GoalArgs, base: &str) -> Result<i32, LinkError> {
    run_goal(
        args,
        &Command::step(base)?,
        &format!("step to {base}"),
        goal_call_timeout(1, 0.0),
    )
}

/// A walk over `bases`; `planned_s` is how long armctl took to plan the
/// same steps itself (0 when it did not), for the wait on the daemon's answer.
pub fn walk(args: &GoalArgs, bases: &[String], planned_s: f64) -> Result<i32, LinkError> {
    let names: Vec<&str> = bases.iter().map(String::as_str).collect();
    let cmd = Command::walk(&names)?;
    run_goal(
        args,
        &cmd,
        &format!("walk {}", names.join(" ")),
        goal_call_timeout(names.len(), planned_s),
    )
}

fn run_goal(
    args: &GoalArgs,
    cmd: &Command,
    what: &str,
    call_timeout: Duration,
) -> Result<i32, LinkError> {
    let c = &args.connection;
    let mut link = c.link()?;
    let response = link.call(cmd, call_timeout)?;
    if !response.is_accepted() {
        if c.json {
            println!(
                "{}",
                serde_json::json!({"accepted": false, "outcome": "rejected", "cause": AbortCause::describe(response.cause), "reason": response.reason.as_str()})
            );
        } else {
            eprintln!("armctl: {what} rejected: {}", response.reason);
        }
        return Ok(1);
    }
    if args.no_wait {
        if c.json {
            println!(
                "{}",
                serde_json::json!({"accepted": true, "goal_id": response.goal_id})
            );
        } else {
            println!("{what}: accepted as goal {}", response.goal_id);
        }
        return Ok(0);
    }
    let bar = (!c.json).then(|| {
        let bar = ProgressBar::new(1000);
        bar.set_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {msg}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(format!("goal {}", response.goal_id));
        bar
    });
    let result = link.wait_for_goal(
        response.goal_id,
        Duration::from_secs_f64(args.timeout.max(0.1)),
        |s| {
            if let Some(bar) = &bar {
                if s.goal_active != 0 {
                    let total = s.steps_total.max(1) as f32;
                    bar.set_position(
                        (((s.steps_done as f32 + s.step_progress) / total) * 1000.0) as u64,
                    );
                    bar.set_message(format!(
                        "step {}/{} to {}: {}",
                        s.steps_done as u32 + 1,
                        s.steps_total,
                        s.target_base,
                        PhaseCode::describe(s.phase)
                    ));
                }
            }
        },
    )?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    print_result(c.json, what, &result);
    Ok(if result.outcome == OutcomeCode::Succeeded {
        0
    } else {
        1
    })
}

fn print_result(json: bool, what: &str, r: &GoalResult) {
    if json {
        println!(
            "{}",
            serde_json::json!({
                "accepted": true,
                "goal_id": r.goal_id,
                "outcome": r.outcome.name(),
                "cause": r.cause.name(),
                "reason": r.reason,
                "duration_s": r.duration_s,
                "status": status_view::to_json(&r.final_status),
            })
        );
    } else if r.outcome == OutcomeCode::Succeeded {
        println!("{what}: succeeded in {:.2} s", r.duration_s);
    } else {
        println!("{what}: {}: {}", r.outcome.name(), r.reason);
    }
}
