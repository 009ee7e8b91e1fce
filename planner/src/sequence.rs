//! Sequences (issue 16): typed entries, their dry run and their wire form.
//!
//! - [`Sequence`]: steps, walks, `walk --to` targets, waits and checkpoints, with
//!   bases as indices into the world (armctl reads them from a TOML file).
//! - [`Planner::rehearse`]: every entry planned in order, each from the stance and
//!   joints the one before leaves the arm in, as `armctl sequence check` prints it and
//!   as `armctl sequence run` refuses a sequence before anything moves.
//! - [`Sequence::to_wire`] and [`Sequence::from_wire`]: what crosses to the daemon (a
//!   `walk --to` crosses as the walk of its route, found by the rehearsal).
use crate::route::RouteError;
use crate::stance::Stance;
use crate::step_plan::{PlanError, Planner, StepPlan};
use inchworm_kinematics::{JointVector, World};
use inchworm_protocol::{
    Name, SequenceItem, SequenceItemKind, SequenceRequest, MAX_SEQUENCE_ENTRIES,
    MAX_SEQUENCE_ITEMS, MAX_SEQUENCE_WAIT_S, MAX_WALK_BASES,
};
use thiserror::Error;

/// One entry of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub enum SequenceEntry {
    /// A step of the free end onto the base.
    Step(usize),
    /// One goal of several steps, in order.
    Walk(Vec<usize>),
    /// The fewest steps to the base, as `armctl walk --to` finds them.
    WalkTo(usize),
    /// A wait in double support (s, finite, 0 to [`MAX_SEQUENCE_WAIT_S`]).
    Wait(f64),
    /// A hold until `armctl proceed`, with its label.
    Checkpoint(String),
}

impl SequenceEntry {
    /// The entry for people: `step wall`, `walk wall ceiling`, `wait 2 s`.
    pub fn describe(&self, world: &World) -> String {
        let name = |b: &usize| world.bases.get(*b).map_or("?", |b| b.name.as_str());
        match self {
            SequenceEntry::Step(b) => format!("step {}", name(b)),
            SequenceEntry::Walk(bs) => {
                let names: Vec<&str> = bs.iter().map(name).collect();
                format!("walk {}", names.join(" "))
            }
            SequenceEntry::WalkTo(b) => format!("walk --to {}", name(b)),
            SequenceEntry::Wait(s) => format!("wait {s} s"),
            SequenceEntry::Checkpoint(label) => format!("checkpoint \"{label}\""),
        }
    }
}

/// A sequence: its name and entries (numbered from 1 for people).
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    pub name: String,
    pub entries: Vec<SequenceEntry>,
}

/// Why an entry cannot be part of a sequence, whatever the arm's state.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EntryError {
    #[error("a wait of {seconds} s: a wait is a finite number of seconds from 0 to {max}")]
    Wait { seconds: f64, max: f64 },
    #[error("a walk of {count} bases: a walk takes 1 to {max}")]
    WalkLength { count: usize, max: usize },
    #[error(
        "the checkpoint label `{label}` is {len} bytes, more than the {limit} the wire carries"
    )]
    LabelTooLong {
        label: String,
        len: usize,
        limit: usize,
    },
}

/// Why a sequence as a whole cannot be sent.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SequenceShapeError {
    #[error("the sequence has no entries")]
    Empty,
    #[error("the sequence has {count} entries, more than the {max} one sequence holds")]
    TooManyEntries { count: usize, max: usize },
    #[error("the sequence takes {count} wire items (one per step, per walk base, per wait and checkpoint), more than the {max} one sequence holds")]
    TooManyItems { count: usize, max: usize },
    #[error("the sequence's name `{name}` is longer than the {limit} bytes the wire carries")]
    NameTooLong { name: String, limit: usize },
    #[error("entry {entry}: {source}")]
    Entry {
        entry: usize,
        #[source]
        source: EntryError,
    },
}

/// Why an entry cannot be done from where the sequence brings the arm.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EntryPlanError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Route(#[from] RouteError),
}

/// The dry run refuses the whole sequence at the first entry that cannot be done.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("entry {entry} ({what}) cannot be done: {source}")]
pub struct RehearsalError {
    /// The entry, from 1.
    pub entry: usize,
    /// The entry for people.
    pub what: String,
    #[source]
    pub source: Box<EntryPlanError>,
}

/// One entry as rehearsed: its steps (none for a wait or a checkpoint).
#[derive(Debug, Clone)]
pub struct RehearsedEntry {
    pub steps: Vec<StepPlan>,
}

impl RehearsedEntry {
    /// The motion of its steps (s).
    pub fn motion_s(&self) -> f64 {
        self.steps.iter().map(StepPlan::motion_duration).sum()
    }
}

/// Every entry's plan, in order.
#[derive(Debug, Clone)]
pub struct Rehearsal {
    pub entries: Vec<RehearsedEntry>,
}

impl Rehearsal {
    /// The motion of every step (s).
    pub fn motion_s(&self) -> f64 {
        self.entries.iter().map(RehearsedEntry::motion_s).sum()
    }
}

impl Sequence {
    /// Checks what holds whatever the arm's state: not empty, not too long, every wait
    /// and walk within its bounds, every label on the wire whole.
    pub fn check_shape(&self) -> Result<(), SequenceShapeError> {
        if self.entries.is_empty() {
            return Err(SequenceShapeError::Empty);
        }
        if self.entries.len() > MAX_SEQUENCE_ENTRIES {
            return Err(SequenceShapeError::TooManyEntries {
                count: self.entries.len(),
                max: MAX_SEQUENCE_ENTRIES,
            });
        }
        if Name::checked(&self.name).is_err() {
            return Err(SequenceShapeError::NameTooLong {
                name: self.name.clone(),
                limit: inchworm_protocol::NAME_BYTES,
            });
        }
        for (i, e) in self.entries.iter().enumerate() {
            entry_shape(e).map_err(|source| SequenceShapeError::Entry {
                entry: i + 1,
                source,
            })?;
        }
        Ok(())
    }

    /// The wire form, with each `walk --to` as the walk of its rehearsed route (an
    /// entry with no steps sends no item). `rehearsal` is this sequence's.
    pub fn to_wire(
        &self,
        rehearsal: &Rehearsal,
        world: &World,
    ) -> Result<SequenceRequest, SequenceShapeError> {
        self.check_shape()?;
        let mut items = Vec::new();
        for (i, (entry, plan)) in self.entries.iter().zip(&rehearsal.entries).enumerate() {
            let item = |kind: SequenceItemKind, base: &str, wait_ms: u32| SequenceItem {
                entry: (i + 1) as u16,
                kind: kind as u8,
                _pad: 0,
                wait_ms,
                base: Name::new(base),
            };
            let base = |b: usize| world.bases[b].name.as_str();
            match entry {
                SequenceEntry::Step(b) => items.push(item(SequenceItemKind::Step, base(*b), 0)),
                SequenceEntry::Walk(_) | SequenceEntry::WalkTo(_) => {
                    for s in &plan.steps {
                        items.push(item(SequenceItemKind::Walk, base(s.target_base), 0));
                    }
                }
                SequenceEntry::Wait(s) => items.push(item(
                    SequenceItemKind::Wait,
                    "",
                    (s * 1000.0).round() as u32,
                )),
                SequenceEntry::Checkpoint(label) => {
                    items.push(item(SequenceItemKind::Checkpoint, label, 0))
                }
            }
        }
        if items.len() > MAX_SEQUENCE_ITEMS {
            return Err(SequenceShapeError::TooManyItems {
                count: items.len(),
                max: MAX_SEQUENCE_ITEMS,
            });
        }
        let mut wire = SequenceRequest::none();
        wire.name = Name::new(&self.name);
        wire.entries = self.entries.len() as u16;
        wire.count = items.len() as u16;
        for (slot, item) in wire.items.iter_mut().zip(items) {
            *slot = item;
        }
        Ok(wire)
    }

    /// The sequence a daemon received, with each entry's number from the wire (a
    /// `walk --to` arrives as a walk; an entry that sent no item is absent).
    pub fn from_wire(
        wire: &SequenceRequest,
        planner: &Planner,
    ) -> Result<Vec<(usize, SequenceEntry)>, WireSequenceError> {
        let entries = usize::from(wire.entries);
        if entries == 0 || entries > MAX_SEQUENCE_ENTRIES {
            return Err(WireSequenceError::Entries { entries });
        }
        if usize::from(wire.count) > MAX_SEQUENCE_ITEMS {
            return Err(WireSequenceError::Items {
                count: usize::from(wire.count),
            });
        }
        let mut out: Vec<(usize, SequenceEntry)> = Vec::new();
        for item in wire.items() {
            let entry = usize::from(item.entry);
            let last = out.last().map_or(0, |(n, _)| *n);
            let kind = SequenceItemKind::try_from(item.kind)
                .map_err(|e| WireSequenceError::Kind { entry, source: e })?;
            let continues = kind == SequenceItemKind::Walk
                && entry == last
                && matches!(out.last(), Some((_, SequenceEntry::Walk(_))));
            if !continues && (entry <= last || entry > entries) {
                return Err(WireSequenceError::Order { entry, entries });
            }
            let base = || {
                planner
                    .resolve(item.base.as_str())
                    .map_err(|source| WireSequenceError::Base { entry, source })
            };
            match kind {
                SequenceItemKind::Step => out.push((entry, SequenceEntry::Step(base()?))),
                SequenceItemKind::Walk => {
                    let b = base()?;
                    match out.last_mut() {
                        Some((_, SequenceEntry::Walk(bases))) if continues => {
                            if bases.len() >= MAX_WALK_BASES {
                                return Err(WireSequenceError::Entry {
                                    entry,
                                    source: EntryError::WalkLength {
                                        count: bases.len() + 1,
                                        max: MAX_WALK_BASES,
                                    },
                                });
                            }
                            bases.push(b)
                        }
                        _ => out.push((entry, SequenceEntry::Walk(vec![b]))),
                    }
                }
                SequenceItemKind::Wait => {
                    out.push((entry, SequenceEntry::Wait(f64::from(item.wait_ms) / 1000.0)))
                }
                SequenceItemKind::Checkpoint => out.push((
                    entry,
                    SequenceEntry::Checkpoint(item.base.as_str().to_string()),
                )),
            }
            if let Some((_, e)) = out.last() {
                entry_shape(e).map_err(|source| WireSequenceError::Entry { entry, source })?;
            }
        }
        Ok(out)
    }
}

/// A wire sequence the daemon refuses.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WireSequenceError {
    #[error("a sequence of {entries} entries: it takes 1 to {MAX_SEQUENCE_ENTRIES}")]
    Entries { entries: usize },
    #[error("a sequence of {count} items: it takes at most {MAX_SEQUENCE_ITEMS}")]
    Items { count: usize },
    #[error("entry {entry}: {source}")]
    Kind {
        entry: usize,
        #[source]
        source: inchworm_protocol::UnknownCode,
    },
    #[error(
        "entry {entry} is out of order or beyond the {entries} entries the sequence says it has"
    )]
    Order { entry: usize, entries: usize },
    #[error("entry {entry}: {source}")]
    Base {
        entry: usize,
        #[source]
        source: PlanError,
    },
    #[error("entry {entry}: {source}")]
    Entry {
        entry: usize,
        #[source]
        source: EntryError,
    },
}

/// The bounds of one entry (the rule of both the file and the wire).
fn entry_shape(entry: &SequenceEntry) -> Result<(), EntryError> {
    match entry {
        SequenceEntry::Wait(s) if !(s.is_finite() && (0.0..=MAX_SEQUENCE_WAIT_S).contains(s)) => {
            Err(EntryError::Wait {
                seconds: *s,
                max: MAX_SEQUENCE_WAIT_S,
            })
        }
        SequenceEntry::Walk(bases) if bases.is_empty() || bases.len() > MAX_WALK_BASES => {
            Err(EntryError::WalkLength {
                count: bases.len(),
                max: MAX_WALK_BASES,
            })
        }
        SequenceEntry::Checkpoint(label) => match Name::checked(label) {
            Ok(_) => Ok(()),
            Err(e) => Err(EntryError::LabelTooLong {
                label: label.clone(),
                len: e.len,
                limit: e.limit,
            }),
        },
        _ => Ok(()),
    }
}

impl Planner<'_> {
    /// Plans every entry of `sequence` in order from `stance` and `q`, each from where
    /// the one before leaves the arm; refuses the whole sequence at the first entry
    /// that cannot be done, naming it.
    pub fn rehearse(
        &self,
        sequence: &Sequence,
        stance: Stance,
        q: JointVector,
    ) -> Result<Rehearsal, RehearsalError> {
        let (mut stance, mut q) = (stance, q);
        let mut entries = Vec::with_capacity(sequence.entries.len());
        for (i, entry) in sequence.entries.iter().enumerate() {
            let refused = |source: EntryPlanError| RehearsalError {
                entry: i + 1,
                what: entry.describe(self.world),
                source: Box::new(source),
            };
            let steps: Vec<StepPlan> = match entry {
                SequenceEntry::Step(b) => {
                    vec![self
                        .plan_step(stance, q, *b)
                        .map_err(|e| refused(e.into()))?]
                }
                SequenceEntry::Walk(bases) => {
                    let walk = self
                        .plan_walk(stance, q, bases)
                        .map_err(|e| refused(e.into()))?;
                    (0..walk.len())
                        .filter_map(|k| walk.step(k).copied())
                        .collect()
                }
                SequenceEntry::WalkTo(b) => {
                    self.route(stance, q, *b)
                        .map_err(|e| refused(e.into()))?
                        .steps
                }
                SequenceEntry::Wait(_) | SequenceEntry::Checkpoint(_) => Vec::new(),
            };
            if let Some(last) = steps.last() {
                stance = last.after;
                q = last.latch_q;
            }
            entries.push(RehearsedEntry { steps });
        }
        Ok(Rehearsal { entries })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::{ArmModel, World};

    fn setup() -> (ArmModel, World) {
        (
            ArmModel::preset("default").unwrap(),
            World::preset("default").unwrap(),
        )
    }

    fn sequence(entries: Vec<SequenceEntry>) -> Sequence {
        Sequence {
            name: "test".into(),
            entries,
        }
    }

    #[test]
    fn a_sequence_round_trips_the_wire_with_its_entry_numbers() {
        let (model, world) = setup();
        let planner = crate::testing::planner(&model, &world);
        let (wall, ceiling) = (
            planner.resolve("wall").unwrap(),
            planner.resolve("ceiling").unwrap(),
        );
        let s = sequence(vec![
            SequenceEntry::Step(wall),
            SequenceEntry::Checkpoint("look".into()),
            SequenceEntry::Wait(1.5),
            SequenceEntry::Walk(vec![ceiling]),
        ]);
        let start = Stance::initial(planner.world);
        let q = JointVector::from(world.home);
        let rehearsal = planner.rehearse(&s, start, q).unwrap();
        assert_eq!(rehearsal.entries[0].steps.len(), 1);
        assert!(rehearsal.entries[1].steps.is_empty());
        let wire = s.to_wire(&rehearsal, planner.world).unwrap();
        let back = Sequence::from_wire(&wire, &planner).unwrap();
        assert_eq!(
            back,
            vec![
                (1, SequenceEntry::Step(wall)),
                (2, SequenceEntry::Checkpoint("look".into())),
                (3, SequenceEntry::Wait(1.5)),
                (4, SequenceEntry::Walk(vec![ceiling])),
            ]
        );
    }

    #[test]
    fn the_rehearsal_names_the_first_entry_that_cannot_be_done() {
        let (model, world) = setup();
        let planner = crate::testing::planner(&model, &world);
        let floor = planner.resolve("floor").unwrap();
        let wall = planner.resolve("wall").unwrap();
        // The support end stands on the floor: a step onto it is refused.
        let s = sequence(vec![
            SequenceEntry::Wait(0.0),
            SequenceEntry::Step(floor),
            SequenceEntry::Step(wall),
        ]);
        let start = Stance::initial(planner.world);
        let q = JointVector::from(world.home);
        let e = planner.rehearse(&s, start, q).unwrap_err();
        assert_eq!(e.entry, 2);
        assert_eq!(e.what, "step floor");
        assert!(
            matches!(
                *e.source,
                EntryPlanError::Plan(PlanError::OccupiedBySupport { .. })
            ),
            "{e}"
        );
    }

    #[test]
    fn shapes_out_of_bounds_are_refused_naming_the_entry() {
        assert_eq!(
            sequence(vec![]).check_shape(),
            Err(SequenceShapeError::Empty)
        );
        let e = sequence(vec![
            SequenceEntry::Checkpoint("a".into()),
            SequenceEntry::Wait(-1.0),
        ])
        .check_shape()
        .unwrap_err();
        assert!(
            matches!(
                e,
                SequenceShapeError::Entry {
                    entry: 2,
                    source: EntryError::Wait { .. }
                }
            ),
            "{e}"
        );
        let long = sequence(vec![SequenceEntry::Wait(0.0); MAX_SEQUENCE_ENTRIES + 1]);
        assert!(matches!(
            long.check_shape(),
            Err(SequenceShapeError::TooManyEntries { count: 33, .. })
        ));
    }
}
