//! The sequence file (TOML), read into the planner's typed [`Sequence`]:
//!
//! ```toml
//! name = "floor-wall-ceiling"     # optional: the file's stem otherwise
//! [[entry]]
//! step = "wall"                   # a step onto a base
//! [[entry]]
//! checkpoint = "wall latch"       # hold in double support until `armctl proceed`
//! [[entry]]
//! wait = 1.5                      # seconds at rest
//! [[entry]]
//! walk = ["ceiling", "wall"]      # one goal of several steps
//! [[entry]]
//! walk_to = "floor"               # the fewest steps to a base (as `armctl walk --to`)
//! ```
//!
//! Every wrong file is refused with the entry and the line: an unknown key, an
//! unknown base, a negative wait, an empty or too long sequence.
use inchworm_planner::sequence::{Sequence, SequenceEntry, SequenceShapeError};
use inchworm_planner::step_plan::{PlanError, Planner};
use serde::Deserialize;
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileForm {
    name: Option<String>,
    #[serde(default)]
    entry: Vec<toml::Spanned<EntryForm>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum EntryForm {
    Step(String),
    Walk(Vec<String>),
    WalkTo(String),
    Wait(f64),
    Checkpoint(String),
}

/// Why a sequence file is refused.
#[derive(Debug, Error)]
pub enum SequenceFileError {
    #[error("cannot read the sequence file {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}{}: {message} (entries are [[entry]] tables of one key: step, walk, walk_to, wait or checkpoint)", at_line(*line))]
    Syntax {
        path: String,
        line: Option<usize>,
        message: String,
    },
    #[error("{path}:{line}: entry {entry}: {source}")]
    Base {
        path: String,
        entry: usize,
        line: usize,
        #[source]
        source: Box<PlanError>,
    },
    #[error("{path}{}: {source}", at_line(*line))]
    Shape {
        path: String,
        line: Option<usize>,
        #[source]
        source: SequenceShapeError,
    },
}

fn at_line(line: Option<usize>) -> String {
    line.map_or(String::new(), |l| format!(":{l}"))
}

/// The line (from 1) of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Reads the sequence file at `path`, naming its bases in the planner's world.
pub fn read(path: &Path, planner: &Planner) -> Result<Sequence, SequenceFileError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SequenceFileError::Read {
        path: shown.clone(),
        source,
    })?;
    let stem = path
        .file_stem()
        .map_or("sequence".to_string(), |s| s.to_string_lossy().into_owned());
    parse(&text, &shown, &stem, planner)
}

/// Parses `text` (from `path`, for messages; `stem` names an unnamed sequence).
pub fn parse(
    text: &str,
    path: &str,
    stem: &str,
    planner: &Planner,
) -> Result<Sequence, SequenceFileError> {
    let form: FileForm = toml::from_str(text).map_err(|e| SequenceFileError::Syntax {
        path: path.to_string(),
        line: e.span().map(|s| line_of(text, s.start)),
        message: e.message().to_string(),
    })?;
    let lines: Vec<usize> = form
        .entry
        .iter()
        .map(|e| line_of(text, e.span().start))
        .collect();
    let mut entries = Vec::with_capacity(form.entry.len());
    for (i, spanned) in form.entry.into_iter().enumerate() {
        let base = |name: &str| {
            planner
                .resolve(name)
                .map_err(|source| SequenceFileError::Base {
                    path: path.to_string(),
                    entry: i + 1,
                    line: lines[i],
                    source: Box::new(source),
                })
        };
        entries.push(match spanned.into_inner() {
            EntryForm::Step(b) => SequenceEntry::Step(base(&b)?),
            EntryForm::Walk(bs) => {
                SequenceEntry::Walk(bs.iter().map(|b| base(b)).collect::<Result<Vec<_>, _>>()?)
            }
            EntryForm::WalkTo(b) => SequenceEntry::WalkTo(base(&b)?),
            EntryForm::Wait(s) => SequenceEntry::Wait(s),
            EntryForm::Checkpoint(label) => SequenceEntry::Checkpoint(label),
        });
    }
    let sequence = Sequence {
        name: form.name.unwrap_or_else(|| stem.to_string()),
        entries,
    };
    sequence
        .check_shape()
        .map_err(|source| SequenceFileError::Shape {
            path: path.to_string(),
            line: match &source {
                SequenceShapeError::Entry { entry, .. } => lines.get(entry - 1).copied(),
                _ => None,
            },
            source,
        })?;
    Ok(sequence)
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::{ArmModel, World};
    use inchworm_planner::sequence::EntryError;

    fn parsed(text: &str) -> Result<Sequence, SequenceFileError> {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let planner = inchworm_planner::testing::planner(&model, &world);
        parse(text, "t.toml", "t", &planner)
    }

    #[test]
    fn every_kind_of_entry_is_read_in_order() {
        let s = parsed(
            "name = \"tour\"\n[[entry]]\nstep = \"wall\"\n[[entry]]\ncheckpoint = \"look\"\n[[entry]]\nwait = 1.5\n[[entry]]\nwalk = [\"ceiling\", \"wall\"]\n[[entry]]\nwalk_to = \"floor\"\n",
        )
        .unwrap();
        assert_eq!(s.name, "tour");
        assert_eq!(
            s.entries,
            vec![
                SequenceEntry::Step(1),
                SequenceEntry::Checkpoint("look".into()),
                SequenceEntry::Wait(1.5),
                SequenceEntry::Walk(vec![2, 1]),
                SequenceEntry::WalkTo(0),
            ]
        );
    }

    #[test]
    fn an_unknown_key_is_refused_with_its_line() {
        let e = parsed("[[entry]]\nstep = \"wall\"\n[[entry]]\nstpe = \"ceiling\"\n").unwrap_err();
        match &e {
            SequenceFileError::Syntax { line, message, .. } => {
                assert_eq!(*line, Some(4), "{e}");
                assert!(message.contains("stpe"), "{e}");
            }
            other => panic!("{other}"),
        }
        let e = parsed("speed = 2\n[[entry]]\nstep = \"wall\"\n").unwrap_err();
        assert!(
            matches!(e, SequenceFileError::Syntax { line: Some(1), .. }),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_base_names_the_entry_and_its_line() {
        let e = parsed("[[entry]]\nstep = \"wall\"\n\n[[entry]]\nwalk = [\"ceiling\", \"roof\"]\n")
            .unwrap_err();
        match &e {
            SequenceFileError::Base {
                entry,
                line,
                source,
                ..
            } => {
                let PlanError::UnknownBase { name, .. } = source.as_ref() else {
                    panic!("{e}");
                };
                assert_eq!((*entry, *line), (2, 4), "{e}");
                assert_eq!(name, "roof");
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn a_negative_wait_names_the_entry_and_its_line() {
        let e = parsed("[[entry]]\nstep = \"wall\"\n[[entry]]\nwait = -2.0\n").unwrap_err();
        assert!(
            matches!(
                &e,
                SequenceFileError::Shape {
                    line: Some(3),
                    source: SequenceShapeError::Entry {
                        entry: 2,
                        source: EntryError::Wait { .. }
                    },
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string()
                .starts_with("t.toml:3: entry 2: a wait of -2 s"),
            "{e}"
        );
    }

    #[test]
    fn an_empty_or_too_long_sequence_is_refused() {
        let e = parsed("name = \"nothing\"\n").unwrap_err();
        assert!(
            matches!(
                e,
                SequenceFileError::Shape {
                    source: SequenceShapeError::Empty,
                    ..
                }
            ),
            "{e}"
        );
        let long = "[[entry]]\nwait = 0\n".repeat(33);
        let e = parsed(&long).unwrap_err();
        assert!(
            matches!(
                e,
                SequenceFileError::Shape {
                    source: SequenceShapeError::TooManyEntries { count: 33, .. },
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn an_entry_of_two_keys_is_refused() {
        let e = parsed("[[entry]]\nstep = \"wall\"\nwait = 1\n").unwrap_err();
        assert!(matches!(e, SequenceFileError::Syntax { .. }), "{e}");
    }
}
