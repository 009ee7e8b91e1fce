//! The sequence runner (issue 16): the daemon's own run of a sequence once it has
//! accepted one, so that the client may go away. It lives on the command thread and
//! never touches the loop: each step or walk entry becomes an ordinary goal that the
//! command service plans and hands over through the same gate as a client's goal
//! ([`Order`]); waits and checkpoints are held here, with the arm at rest in double
//! support where the step before left it. A checkpoint holds until `armctl proceed`,
//! whether a client is there or not. `armctl stop` (or an emergency stop) ends the
//! sequence with one outcome naming the entry. Where it stands is in every status
//! ([`SequenceStatus`]) and, through [`SequenceRunner::record`], in the state folder,
//! so that a daemon that replaces this one says it was interrupted and runs nothing.
use crate::r#loop::abort::Abort;
use crate::r#loop::step_machine::GoalEnd;
use crate::records::sequence_record::SequenceRecord;
use inchworm_kinematics::World;
use inchworm_planner::sequence::SequenceEntry;
use inchworm_protocol::{
    AbortCause, CommandKind, Name, OutcomeCode, Reason, SequenceState, SequenceStatus,
};
use std::time::{Duration, Instant};

/// A goal the runner asks the command service to plan and start.
#[derive(Debug, Clone, PartialEq)]
pub struct Order {
    pub kind: CommandKind,
    pub targets: Vec<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// The entry at `at` has not started.
    Start,
    /// Its goal is being planned (`None`) or runs.
    Goal(Option<u64>),
    Waiting(Instant),
    Checkpoint,
}

struct Run {
    id: u64,
    name: String,
    /// Entries in the file.
    total: u16,
    /// The entries sent, with their numbers in the file.
    entries: Vec<(usize, SequenceEntry)>,
    texts: Vec<String>,
    at: usize,
    stage: Stage,
    /// How the sequence ends once the entry's goal has (a stop asked meanwhile).
    ending: Option<Abort>,
}

impl Run {
    fn number(&self) -> u16 {
        self.entries
            .get(self.at)
            .map_or(self.total, |(n, _)| *n as u16)
    }
    fn text(&self) -> &str {
        self.texts.get(self.at).map_or("", String::as_str)
    }
    fn next_checkpoint(&self) -> u16 {
        self.entries[self.at.min(self.entries.len())..]
            .iter()
            .find(|(_, e)| matches!(e, SequenceEntry::Checkpoint(_)))
            .map_or(0, |(n, _)| *n as u16)
    }
}

/// The newest sequence: the one running, or how the last ended.
pub struct SequenceRunner {
    run: Option<Run>,
    shown: SequenceStatus,
    /// Something a record or a log line should say changed.
    changed: bool,
    /// Lines for the daemon's log.
    said: Vec<String>,
}

impl Default for SequenceRunner {
    fn default() -> Self {
        SequenceRunner::new()
    }
}

impl SequenceRunner {
    pub fn new() -> SequenceRunner {
        SequenceRunner {
            run: None,
            shown: SequenceStatus::none(),
            changed: false,
            said: Vec::new(),
        }
    }

    /// A runner that says a daemon before this one ended while it ran `record`'s
    /// sequence: it runs nothing.
    pub fn interrupted(record: &SequenceRecord) -> SequenceRunner {
        let abort = Abort::interrupted_by_restart(&record.name, record.entry, record.entries);
        let mut r = SequenceRunner::new();
        r.shown = SequenceStatus {
            id: record.id,
            state: SequenceState::Interrupted as u8,
            cause: abort.cause as u8,
            entry: record.entry,
            entries: record.entries,
            next_checkpoint: 0,
            name: Name::new(&record.name),
            entry_text: Reason::new(&record.entry_text),
            reason: abort.reason,
        };
        r.said.push(format!("armd: {}", abort.reason));
        r.changed = true;
        r
    }

    /// A sequence runs or holds at a checkpoint.
    pub fn is_active(&self) -> bool {
        self.run.is_some()
    }

    /// Takes sequence `id` (`entries` as the wire gave them, of `total` in the file).
    pub fn start(
        &mut self,
        id: u64,
        name: &str,
        total: u16,
        entries: Vec<(usize, SequenceEntry)>,
        world: &World,
    ) {
        let texts = entries.iter().map(|(_, e)| e.describe(world)).collect();
        self.said.push(format!(
            "armd: sequence {id} ({name}, {total} entries) accepted"
        ));
        self.run = Some(Run {
            id,
            name: name.to_string(),
            total,
            entries,
            texts,
            at: 0,
            stage: Stage::Start,
            ending: None,
        });
        self.changed = true;
        self.refresh_shown();
    }

    /// Moves the sequence on as far as it goes without the loop, and returns the goal
    /// to start, if the entry it has reached is one.
    pub fn next_order(&mut self, now: Instant) -> Option<Order> {
        loop {
            let run = self.run.as_mut()?;
            match run.stage {
                Stage::Goal(_) | Stage::Checkpoint => return None,
                Stage::Waiting(until) if now < until => return None,
                Stage::Waiting(_) => self.advance(),
                Stage::Start => {
                    let Some((_, entry)) = run.entries.get(run.at) else {
                        self.finish(OutcomeCode::Succeeded, Abort::none());
                        return None;
                    };
                    let order = match entry {
                        SequenceEntry::Step(b) => Some(Order {
                            kind: CommandKind::Step,
                            targets: vec![*b],
                        }),
                        SequenceEntry::Walk(bases) => Some(Order {
                            kind: CommandKind::Walk,
                            targets: bases.clone(),
                        }),
                        // The client sends a `walk --to` as the walk of its route.
                        SequenceEntry::WalkTo(b) => Some(Order {
                            kind: CommandKind::Walk,
                            targets: vec![*b],
                        }),
                        SequenceEntry::Wait(s) => {
                            run.stage = Stage::Waiting(now + Duration::from_secs_f64(*s));
                            None
                        }
                        SequenceEntry::Checkpoint(label) => {
                            run.stage = Stage::Checkpoint;
                            let line = format!(
                                "armd: sequence {} holds at checkpoint {} ({label}): `armctl proceed` goes on",
                                run.id,
                                run.number()
                            );
                            self.said.push(line);
                            None
                        }
                    };
                    self.changed = true;
                    self.refresh_shown();
                    if let Some(order) = order {
                        self.run.as_mut()?.stage = Stage::Goal(None);
                        return Some(order);
                    }
                }
            }
        }
    }

    /// The goal of the present entry was accepted as `goal_id`.
    pub fn goal_accepted(&mut self, goal_id: u64) {
        if let Some(run) = &mut self.run {
            if run.stage == Stage::Goal(None) {
                run.stage = Stage::Goal(Some(goal_id));
            }
        }
    }

    /// The goal of the present entry was refused before it started (`abort`).
    pub fn goal_refused(&mut self, abort: Abort) {
        let Some(run) = &self.run else { return };
        if run.stage != Stage::Goal(None) {
            return;
        }
        let end = run.ending.unwrap_or_else(|| {
            Abort::sequence_entry_failed(
                abort.cause,
                run.number(),
                run.total,
                run.text(),
                abort.reason,
            )
        });
        self.finish(OutcomeCode::Aborted, end);
    }

    /// A goal ended; the runner's own goes to the next entry or ends the sequence.
    pub fn goal_finished(&mut self, end: &GoalEnd) {
        let Some(run) = &self.run else { return };
        if run.stage != Stage::Goal(Some(end.goal_id)) {
            return;
        }
        if let Some(ending) = run.ending {
            self.finish(OutcomeCode::Aborted, ending);
        } else if end.outcome == OutcomeCode::Succeeded {
            self.advance();
        } else {
            let abort = if end.abort.cause == AbortCause::StoppedByRequest {
                Abort::stopped_in_sequence(run.number(), run.total, run.text())
            } else {
                Abort::sequence_entry_failed(
                    end.abort.cause,
                    run.number(),
                    run.total,
                    run.text(),
                    end.abort.reason,
                )
            };
            self.finish(OutcomeCode::Aborted, abort);
        }
    }

    /// `armctl proceed`: goes on from the checkpoint held at. (The refusal is boxed:
    /// an [`Abort`] carries its text inline.)
    pub fn proceed(&mut self) -> Result<(), Box<Abort>> {
        match &self.run {
            Some(run) if run.stage == Stage::Checkpoint => {
                let line = format!(
                    "armd: sequence {} proceeds from checkpoint {}",
                    run.id,
                    run.number()
                );
                self.said.push(line);
                self.advance();
                Ok(())
            }
            _ => Err(Box::new(Abort::not_at_checkpoint(SequenceState::describe(
                self.shown.state,
            )))),
        }
    }

    /// `armctl stop`: the sequence ends in the entry it is on, at once when no goal of
    /// it runs, else when its goal has ended (the loop stops that goal).
    pub fn stop(&mut self) {
        self.end_with(|run| Abort::stopped_in_sequence(run.number(), run.total, run.text()));
    }

    /// An emergency stop (or the daemon leaving) ends the sequence in the entry it is on.
    pub fn end_for(&mut self, why: Abort) {
        self.end_with(|run| {
            Abort::sequence_entry_failed(why.cause, run.number(), run.total, run.text(), why.reason)
        });
    }

    fn end_with(&mut self, abort: impl Fn(&Run) -> Abort) {
        let Some(run) = &mut self.run else { return };
        let end = abort(run);
        if matches!(run.stage, Stage::Goal(_)) {
            run.ending.get_or_insert(end);
        } else {
            self.finish(OutcomeCode::Aborted, end);
        }
    }

    fn advance(&mut self) {
        if let Some(run) = &mut self.run {
            run.at += 1;
            run.stage = Stage::Start;
            self.changed = true;
        }
        self.refresh_shown();
    }

    fn finish(&mut self, outcome: OutcomeCode, abort: Abort) {
        let Some(run) = self.run.take() else { return };
        let succeeded = outcome == OutcomeCode::Succeeded;
        self.shown = SequenceStatus {
            id: run.id,
            state: if succeeded {
                SequenceState::Succeeded
            } else {
                SequenceState::Aborted
            } as u8,
            cause: abort.cause as u8,
            entry: run.number(),
            entries: run.total,
            next_checkpoint: 0,
            name: Name::new(&run.name),
            entry_text: Reason::new(run.text()),
            reason: abort.reason,
        };
        self.said.push(if succeeded {
            format!(
                "armd: sequence {} succeeded ({} entries)",
                run.id, run.total
            )
        } else {
            format!(
                "armd: sequence {} {}: {}",
                run.id,
                outcome.name(),
                abort.reason
            )
        });
        self.changed = true;
    }

    fn refresh_shown(&mut self) {
        let Some(run) = &self.run else { return };
        self.shown = SequenceStatus {
            id: run.id,
            state: if run.stage == Stage::Checkpoint {
                SequenceState::AtCheckpoint
            } else {
                SequenceState::Running
            } as u8,
            cause: AbortCause::None as u8,
            entry: run.number(),
            entries: run.total,
            next_checkpoint: run.next_checkpoint(),
            name: Name::new(&run.name),
            entry_text: Reason::new(run.text()),
            reason: Reason::empty(),
        };
    }

    /// Where the newest sequence stands, for status.
    pub fn status(&self) -> SequenceStatus {
        self.shown
    }

    /// What the state folder should hold, once per change (`None`: nothing changed).
    pub fn record(&mut self) -> Option<SequenceRecord> {
        if !std::mem::take(&mut self.changed) {
            return None;
        }
        let s = &self.shown;
        Some(SequenceRecord {
            id: s.id,
            name: s.name.as_str().to_string(),
            entry: s.entry,
            entries: s.entries,
            entry_text: s.entry_text.as_str().to_string(),
            under_way: self.run.is_some(),
        })
    }

    /// The log lines since the last call.
    pub fn said(&mut self) -> Vec<String> {
        std::mem::take(&mut self.said)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        World::preset("default").unwrap()
    }

    fn runner(entries: Vec<SequenceEntry>) -> SequenceRunner {
        let mut r = SequenceRunner::new();
        let total = entries.len() as u16;
        let numbered = entries
            .into_iter()
            .enumerate()
            .map(|(i, e)| (i + 1, e))
            .collect();
        r.start(9, "test", total, numbered, &world());
        r
    }

    fn end(goal_id: u64, outcome: OutcomeCode, abort: Abort) -> GoalEnd {
        GoalEnd {
            goal_id,
            outcome,
            abort,
        }
    }

    #[test]
    fn a_checkpoint_holds_until_proceed_and_the_sequence_then_runs_to_its_end() {
        let mut r = runner(vec![
            SequenceEntry::Step(1),
            SequenceEntry::Checkpoint("look".into()),
            SequenceEntry::Step(2),
        ]);
        let now = Instant::now();
        assert_eq!(r.status().next_checkpoint, 2);
        let first = r.next_order(now).expect("the step");
        assert_eq!(first.targets, vec![1]);
        r.goal_accepted(100);
        assert_eq!(r.next_order(now), None, "no second goal while one runs");
        r.goal_finished(&end(100, OutcomeCode::Succeeded, Abort::none()));
        assert_eq!(r.next_order(now), None);
        assert_eq!(r.status().state(), Ok(SequenceState::AtCheckpoint));
        assert_eq!(r.status().entry, 2);
        assert_eq!(
            r.next_order(now + Duration::from_secs(60)),
            None,
            "it waits for proceed"
        );
        r.proceed().unwrap();
        assert_eq!(r.next_order(now).unwrap().targets, vec![2]);
        assert!(r.proceed().is_err(), "not at a checkpoint now");
        r.goal_accepted(101);
        r.goal_finished(&end(101, OutcomeCode::Succeeded, Abort::none()));
        assert_eq!(r.next_order(now), None);
        assert_eq!(r.status().state(), Ok(SequenceState::Succeeded));
        assert!(!r.is_active());
    }

    #[test]
    fn a_stop_during_a_goal_ends_the_sequence_once_naming_the_entry() {
        let mut r = runner(vec![
            SequenceEntry::Wait(0.0),
            SequenceEntry::Step(1),
            SequenceEntry::Step(2),
        ]);
        let now = Instant::now();
        assert!(r.next_order(now).is_some());
        r.goal_accepted(7);
        r.stop();
        assert!(r.is_active(), "it ends when the goal has");
        r.goal_finished(&end(7, OutcomeCode::Aborted, Abort::stopped()));
        let s = r.status();
        assert_eq!(s.state(), Ok(SequenceState::Aborted));
        assert_eq!(s.cause, AbortCause::StoppedInSequence as u8);
        assert_eq!(s.entry, 2);
        assert_eq!(
            s.reason.as_str(),
            "stopped by request in sequence entry 2 of 3 (step wall)"
        );
        let ended: Vec<String> = r
            .said()
            .into_iter()
            .filter(|l| l.contains("aborted"))
            .collect();
        assert_eq!(ended.len(), 1, "{ended:?}");
        r.goal_finished(&end(7, OutcomeCode::Aborted, Abort::stopped()));
        assert_eq!(r.status(), s, "a second end changes nothing");
    }

    #[test]
    fn a_refused_entry_ends_the_sequence_with_its_cause() {
        let mut r = runner(vec![SequenceEntry::Step(1)]);
        r.next_order(Instant::now()).unwrap();
        r.goal_refused(Abort::plan_refused("blocked"));
        let s = r.status();
        assert_eq!(s.cause, AbortCause::PlanRefused as u8);
        assert_eq!(
            s.reason.as_str(),
            "sequence entry 1 of 1 (step wall): blocked"
        );
    }

    #[test]
    fn a_record_of_a_sequence_under_way_reads_back_as_interrupted() {
        let mut r = runner(vec![
            SequenceEntry::Checkpoint("a".into()),
            SequenceEntry::Step(1),
        ]);
        r.next_order(Instant::now());
        let record = r.record().expect("changed");
        assert!(record.under_way);
        let after = SequenceRunner::interrupted(&record);
        let s = after.status();
        assert_eq!(s.state(), Ok(SequenceState::Interrupted));
        assert_eq!(s.cause, AbortCause::InterruptedByRestart as u8);
        assert_eq!(s.entry, 1);
        assert!(!after.is_active(), "nothing runs");
    }
}
