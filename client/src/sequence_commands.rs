//! `armctl sequence check FILE`, `armctl sequence run FILE` and `armctl proceed`.
//!
//! The dry run is armctl's, as for `armctl plan` and `route`: it loads the arm and
//! world armd was started with, checks them against the fingerprints in the daemon's
//! status, takes the stance and joints from that status and calls the planner armd
//! runs (`Planner::rehearse`), every entry from where the one before leaves the arm.
//! `run` does the same dry run first (nothing is sent if any entry cannot be done),
//! then hands the sequence to the daemon, which owns it from then on: armctl only
//! follows the status, and may go away.
use crate::daemon_link::{DaemonLink, LinkError};
use crate::goal_commands::{Connection, GoalArgs};
use crate::plan_commands::{self, PlanCommandError, Setup, Standing};
use crate::sequence_file::{self, SequenceFileError};
use clap::{Args, Subcommand};
use inchworm_planner::sequence::SequenceShapeError;
use inchworm_planner::sequence::{Rehearsal, RehearsalError, Sequence, SequenceEntry};
use inchworm_protocol::{
    goal_call_timeout, goal_id, AbortCause, Command, SequenceState, SequenceStatus,
};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use thiserror::Error;

#[derive(Debug, Subcommand)]
pub enum SequenceCommand {
    /// Dry-run every entry in order from where the arm stands, with the daemon's
    /// planner: each step's motion time and nearest obstacle, and the total; or the
    /// first entry that cannot be done and why (exit 1). Nothing moves.
    Check {
        file: PathBuf,
        #[command(flatten)]
        setup: Setup,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Check the sequence as `check` does, then hand it to the daemon, which runs it
    /// (armctl may go away); follows it to its end unless --no-wait. At a checkpoint
    /// the arm holds until `armctl proceed`.
    Run {
        file: PathBuf,
        #[command(flatten)]
        setup: Setup,
        #[command(flatten)]
        goal: GoalArgs,
    },
}

#[derive(Debug, Args)]
pub struct SequenceArgs {
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    #[command(subcommand)]
    pub command: SequenceCommand,
}

#[derive(Debug, Error)]
pub enum SequenceCommandError {
    #[error(transparent)]
    File(#[from] SequenceFileError),
    #[error(transparent)]
    Standing(#[from] PlanCommandError),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("the sequence cannot be sent: {0}")]
    Wire(#[from] SequenceShapeError),
}

/// `armctl sequence ...`.
pub fn run(args: &SequenceArgs) -> Result<i32, SequenceCommandError> {
    match &args.command {
        SequenceCommand::Check { file, setup, json } => check(&args.instance, file, setup, *json),
        SequenceCommand::Run { file, setup, goal } => {
            run_sequence(&args.instance, file, setup, goal)
        }
    }
}

/// The daemon's setup and stance, the file, and its dry run.
fn rehearse(
    instance: &str,
    file: &std::path::Path,
    setup: &Setup,
) -> Result<(Standing, Sequence, Result<Rehearsal, RehearsalError>), SequenceCommandError> {
    let st = plan_commands::standing(instance, setup)?;
    let planner = st.planner();
    let sequence = sequence_file::read(file, &planner)?;
    let rehearsal = planner.rehearse(&sequence, st.stance, st.q);
    Ok((st, sequence, rehearsal))
}

fn check(
    instance: &str,
    file: &std::path::Path,
    setup: &Setup,
    json_out: bool,
) -> Result<i32, SequenceCommandError> {
    let start = Instant::now();
    let (st, sequence, rehearsal) = rehearse(instance, file, setup)?;
    let plan_s = start.elapsed().as_secs_f64();
    match rehearsal {
        Ok(r) => {
            if json_out {
                println!("{}", rehearsal_json(&st, &sequence, &r, plan_s));
            } else {
                print_rehearsal(&st, &sequence, &r, plan_s);
            }
            Ok(0)
        }
        Err(e) => {
            print_refusal(json_out, &sequence, &e);
            Ok(1)
        }
    }
}

fn print_refusal(json_out: bool, sequence: &Sequence, e: &RehearsalError) {
    if json_out {
        println!(
            "{}",
            json!({"accepted": false, "sequence": sequence.name, "entry": e.entry, "what": e.what, "reason": e.source.to_string()})
        );
    } else {
        println!("sequence {} refused: {e}; nothing moved", sequence.name);
    }
}

fn waits_s(sequence: &Sequence) -> f64 {
    sequence
        .entries
        .iter()
        .map(|e| match e {
            SequenceEntry::Wait(s) => *s,
            _ => 0.0,
        })
        .sum()
}

fn print_rehearsal(st: &Standing, sequence: &Sequence, r: &Rehearsal, plan_s: f64) {
    let planner = st.planner();
    println!(
        "sequence {}: {} entries from `{}`, every one can be done (planned in {plan_s:.2} s); nothing moved",
        sequence.name,
        sequence.entries.len(),
        st.world.bases[st.stance.support_base].name
    );
    for (i, (entry, plan)) in sequence.entries.iter().zip(&r.entries).enumerate() {
        let what = entry.describe(&st.world);
        match entry {
            SequenceEntry::Wait(_) => println!("  {:>2}. {what}", i + 1),
            SequenceEntry::Checkpoint(_) => {
                println!("  {:>2}. {what}: holds until `armctl proceed`", i + 1)
            }
            _ if plan.steps.is_empty() => {
                println!("  {:>2}. {what}: an end already holds it (0 steps)", i + 1)
            }
            _ => {
                println!("  {:>2}. {what}: {:.2} s of motion", i + 1, plan.motion_s());
                for s in &plan.steps {
                    let least = s.clearance.least();
                    println!(
                        "        end {} -> {}  {:5.2} s  nearest {:.3} m ({})",
                        s.before.swing().index(),
                        st.world.bases[s.target_base].name,
                        s.motion_duration(),
                        least.distance,
                        plan_commands::what_is_near(&planner, &least)
                    );
                }
            }
        }
    }
    println!(
        "  total: {:.2} s of motion in {} step(s), {:.2} s of waits, and the checkpoints",
        r.motion_s(),
        r.entries.iter().map(|e| e.steps.len()).sum::<usize>(),
        waits_s(sequence)
    );
}

fn rehearsal_json(st: &Standing, sequence: &Sequence, r: &Rehearsal, plan_s: f64) -> Value {
    let planner = st.planner();
    let entries: Vec<Value> = sequence
        .entries
        .iter()
        .zip(&r.entries)
        .enumerate()
        .map(|(i, (entry, plan))| {
            json!({
                "entry": i + 1,
                "what": entry.describe(&st.world),
                "motion_s": plan.motion_s(),
                "steps": plan.steps.iter().map(|s| plan_commands::step_json(&planner, s)).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "accepted": true,
        "sequence": sequence.name,
        "entries": entries,
        "motion_s": r.motion_s(),
        "waits_s": waits_s(sequence),
        "plan_s": plan_s,
    })
}

fn run_sequence(
    instance: &str,
    file: &std::path::Path,
    setup: &Setup,
    goal: &GoalArgs,
) -> Result<i32, SequenceCommandError> {
    let c = &goal.connection;
    let start = Instant::now();
    let (st, sequence, rehearsal) = rehearse(instance, file, setup)?;
    let r = match rehearsal {
        Ok(r) => r,
        Err(e) => {
            print_refusal(c.json, &sequence, &e);
            return Ok(1);
        }
    };
    let wire = sequence.to_wire(&r, &st.world)?;
    let mut link = DaemonLink::open(instance)?;
    let steps = r.entries.iter().map(|e| e.steps.len()).sum();
    let response = link.call(
        &Command::sequence_run(wire),
        goal_call_timeout(steps, start.elapsed().as_secs_f64()),
    )?;
    if !response.is_accepted() {
        if c.json {
            println!(
                "{}",
                json!({"accepted": false, "cause": AbortCause::describe(response.cause), "reason": response.reason.as_str()})
            );
        } else {
            eprintln!(
                "armctl: sequence {} rejected: {}",
                sequence.name, response.reason
            );
        }
        return Ok(1);
    }
    let id = response.goal_id;
    if goal.no_wait {
        if c.json {
            println!("{}", json!({"accepted": true, "sequence_id": id}));
        } else {
            println!("sequence {}: accepted as sequence {id}", sequence.name);
        }
        return Ok(0);
    }
    if !c.json {
        println!(
            "sequence {}: accepted as sequence {id}; the daemon runs it (this command may go away)",
            sequence.name
        );
    }
    let end = follow(&mut link, id, Duration::from_secs_f64(goal.timeout), c.json)?;
    let succeeded = end.state() == Ok(SequenceState::Succeeded);
    if c.json {
        println!(
            "{}",
            json!({"accepted": true, "sequence_id": id, "sequence": sequence_json(&end)})
        );
    } else if succeeded {
        println!(
            "sequence {}: succeeded ({} entries)",
            sequence.name, end.entries
        );
    } else {
        println!(
            "sequence {}: {}: {}",
            sequence.name,
            SequenceState::describe(end.state),
            end.reason
        );
    }
    Ok(if succeeded { 0 } else { 1 })
}

/// Follows sequence `id` in the daemon's status until it ends, saying each entry it
/// reaches (text only); gives up after `timeout` (the sequence goes on either way).
fn follow(
    link: &mut DaemonLink,
    id: u64,
    timeout: Duration,
    json_out: bool,
) -> Result<SequenceStatus, LinkError> {
    let start = Instant::now();
    let mut said = (0, 0u8);
    loop {
        let s = link.status(Duration::from_secs(2))?;
        if !goal_id::issued_by(id, s.daemon_incarnation) {
            return Err(LinkError::DaemonRestarted {
                instance: link.instance().to_string(),
                goal_id: id,
            });
        }
        let q = s.sequence;
        if q.id == id {
            if !q.is_active() {
                return Ok(q);
            }
            if !json_out && said != (q.entry, q.state) {
                said = (q.entry, q.state);
                if q.state() == Ok(SequenceState::AtCheckpoint) {
                    println!(
                        "  entry {}/{}: {}: holding in double support; `armctl proceed` goes on",
                        q.entry, q.entries, q.entry_text
                    );
                } else {
                    println!("  entry {}/{}: {}", q.entry, q.entries, q.entry_text);
                }
            }
        }
        if start.elapsed() >= timeout {
            return Err(LinkError::Timeout {
                instance: link.instance().to_string(),
                timeout_s: timeout.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `armctl proceed`: the running sequence goes on from its checkpoint.
pub fn proceed(c: &Connection) -> Result<i32, LinkError> {
    let link = c.link()?;
    let r = link.call(&Command::proceed(), Duration::from_secs(5))?;
    if c.json {
        println!(
            "{}",
            json!({"accepted": r.is_accepted(), "sequence_id": r.goal_id, "cause": AbortCause::describe(r.cause), "reason": r.reason.as_str()})
        );
    } else if r.is_accepted() {
        println!(
            "proceed: sequence {} goes on from its checkpoint",
            r.goal_id
        );
    } else {
        println!("proceed refused: {}", r.reason);
    }
    Ok(if r.is_accepted() { 0 } else { 1 })
}

/// The status's sequence for scripts (`null` when the daemon has had none).
pub fn sequence_json(q: &SequenceStatus) -> Value {
    if q.state == SequenceState::None as u8 {
        return Value::Null;
    }
    json!({
        "id": q.id,
        "name": q.name.as_str(),
        "state": SequenceState::describe(q.state),
        "entry": q.entry,
        "entries": q.entries,
        "entry_text": q.entry_text.as_str(),
        "next_checkpoint": (q.next_checkpoint != 0).then_some(q.next_checkpoint),
        "cause": (q.cause != AbortCause::None as u8).then(|| AbortCause::describe(q.cause)),
        "reason": (!q.reason.is_empty()).then(|| q.reason.as_str()),
    })
}

/// The status text's sequence line (none when the daemon has had none).
pub fn sequence_text(q: &SequenceStatus) -> Option<String> {
    let state = q.state().ok()?;
    let next = if q.next_checkpoint != 0 {
        format!(", next checkpoint: entry {}", q.next_checkpoint)
    } else {
        String::new()
    };
    match state {
        SequenceState::None => None,
        SequenceState::Running | SequenceState::AtCheckpoint => Some(format!(
            "  sequence {} ({}): {} at entry {}/{}: {}{next}\n",
            q.id,
            q.name,
            state.name(),
            q.entry,
            q.entries,
            q.entry_text
        )),
        SequenceState::Succeeded => Some(format!(
            "  sequence {} ({}): succeeded ({} entries)\n",
            q.id, q.name, q.entries
        )),
        SequenceState::Aborted | SequenceState::Interrupted => Some(format!(
            "  sequence {} ({}): {} at entry {}/{}: {}\n",
            q.id,
            q.name,
            state.name(),
            q.entry,
            q.entries,
            q.reason
        )),
    }
}
