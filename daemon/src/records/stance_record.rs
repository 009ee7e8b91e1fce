//! The daemon's newest stance per instance, kept in the state folder
//! ([`StateDir`]: this user's own, 0700, never through a link), so that a restarted
//! daemon can take back an arm that stands on one end anywhere in the station. The
//! backend reports which end is latched to which base and the joints, but not the
//! support end's roll about its base axis: that comes from here, and only while the
//! backend that the record was made with still runs (same incarnation, same arm and
//! world). The command thread writes it whenever the stance changes (never the loop);
//! armd reads it once, before the loop starts.
//!
//! The file carries a CRC-32 over its content (the backend incarnation included),
//! and its values are checked against their bounds when it is read: a record changed
//! by hand or torn refuses the start, naming the record and the check, instead of
//! sending the next step to the wrong place. The checksum catches edits and damage,
//! not a forger: the folder being this user's own is what keeps others out.
use crate::r#loop::supervision::SetupFingerprints;
use inchworm_kinematics::{ArmEnd, World};
use inchworm_planner::stance::Stance;
use inchworm_protocol::{StateDir, StateDirError};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::PathBuf;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// A stance as a daemon left it, and what it is valid with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StanceRecord {
    /// The backend incarnation the stance was held with.
    pub backend_incarnation: u64,
    /// The setup fingerprint (arm and world) it was held in.
    pub setup_fingerprint: u64,
    /// 0 or 1.
    pub support_end: u8,
    pub support_base: usize,
    /// In [-pi, pi].
    pub support_roll: f64,
    pub swing_base: Option<usize>,
    /// When it was written (seconds since 1970): 0 in a record made to be written,
    /// the file's time in one read back.
    #[serde(default)]
    pub written_unix_s: u64,
}

/// The file: the record and the CRC-32 of its JSON.
#[derive(Debug, Serialize, Deserialize)]
struct RecordFile {
    record: StanceRecord,
    crc32: u32,
}

/// Why a record on disk refuses the start.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("the stance record {path} cannot be read: {source}")]
    Unreadable { path: String, source: StateDirError },
    #[error("the stance record {path} is not a stance record ({reason}): refused; remove it to start without it")]
    Malformed { path: String, reason: String },
    #[error("the stance record {path} fails its checksum (it says {stored:08x}, its content gives {computed:08x}): it was changed after armd wrote it; refused; remove it to start without it")]
    Checksum {
        path: String,
        stored: u32,
        computed: u32,
    },
    #[error(
        "the stance record {path} fails a bound: {check}; refused; remove it to start without it"
    )]
    OutOfBounds { path: String, check: String },
}

impl StanceRecord {
    pub fn of(stance: Stance, backend_incarnation: u64, setup: &SetupFingerprints) -> StanceRecord {
        StanceRecord {
            backend_incarnation,
            setup_fingerprint: setup.setup,
            support_end: stance.support.index() as u8,
            support_base: stance.support_base,
            support_roll: wrap_roll(stance.support_roll),
            swing_base: stance.swing_base,
            written_unix_s: 0,
        }
    }

    pub fn stance(&self) -> Stance {
        Stance {
            support: if self.support_end == 0 {
                ArmEnd::End0
            } else {
                ArmEnd::End1
            },
            support_base: self.support_base,
            support_roll: self.support_roll,
            swing_base: self.swing_base,
        }
    }

    /// The stance, if this record was made with `backend_incarnation` in `setup`.
    pub fn valid_for(&self, backend_incarnation: u64, setup: &SetupFingerprints) -> Option<Stance> {
        (backend_incarnation != 0
            && self.backend_incarnation == backend_incarnation
            && self.setup_fingerprint == setup.setup
            && self.support_end <= 1
            && self.support_roll.is_finite())
        .then(|| self.stance())
    }

    /// The first value outside its bounds in `world`, said for a person.
    pub fn out_of_bounds(&self, world: &World) -> Option<String> {
        let bases = world.bases.len();
        if self.support_end > 1 {
            return Some(format!("support_end {} is not 0 or 1", self.support_end));
        }
        if !self.support_roll.is_finite() || self.support_roll.abs() > PI {
            return Some(format!(
                "support_roll {} is outside [-pi, pi]",
                self.support_roll
            ));
        }
        if self.support_base >= bases {
            return Some(format!(
                "support_base {} is not a base of world {} ({bases} bases)",
                self.support_base, world.name
            ));
        }
        match self.swing_base {
            Some(b) if b >= bases => Some(format!(
                "swing_base {b} is not a base of world {} ({bases} bases)",
                world.name
            )),
            Some(b) if b == self.support_base => {
                Some(format!("swing_base {b} is the support base too"))
            }
            _ => None,
        }
    }

    /// The log line a daemon that adopts this record writes.
    pub fn adoption(&self) -> String {
        format!(
            "{} (support end {} on base #{}, roll {:.4} rad)",
            adopted_from(self.written_unix_s),
            self.support_end,
            self.support_base,
            self.support_roll
        )
    }
}

/// `stance adopted from the record of <time>`, for the record written at `unix_s`
/// (the log's words and status's).
pub fn adopted_from(unix_s: u64) -> String {
    let when = UNIX_EPOCH + Duration::from_secs(unix_s);
    format!(
        "stance adopted from the record of {}",
        humantime::format_rfc3339_seconds(when)
    )
}

/// `roll` in [-pi, pi] (a roll about the base axis is the same a turn away).
fn wrap_roll(roll: f64) -> f64 {
    if (-PI..=PI).contains(&roll) {
        roll
    } else {
        (roll + PI).rem_euclid(2.0 * PI) - PI
    }
}

fn crc_of(record: &StanceRecord) -> u32 {
    let json = serde_json::to_string(record).expect("a record serialises");
    crc32fast::hash(json.as_bytes())
}

fn name(instance: &str) -> String {
    format!("{instance}.stance.json")
}

/// Where the record of `instance` is kept (for messages).
pub fn path(instance: &str) -> PathBuf {
    inchworm_protocol::default_location().join(name(instance))
}

/// The record an earlier daemon of `instance` left, checked against `world`:
/// `Ok(None)` when there is none, an error naming the check when one fails.
pub fn read(instance: &str, world: &World) -> Result<Option<StanceRecord>, RecordError> {
    let shown = path(instance).display().to_string();
    let dir = StateDir::open().map_err(|source| RecordError::Unreadable {
        path: shown.clone(),
        source,
    })?;
    let Some(text) = dir
        .read(&name(instance))
        .map_err(|source| RecordError::Unreadable {
            path: shown.clone(),
            source,
        })?
    else {
        return Ok(None);
    };
    let file: RecordFile = serde_json::from_str(&text).map_err(|e| RecordError::Malformed {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let computed = crc_of(&file.record);
    if computed != file.crc32 {
        return Err(RecordError::Checksum {
            path: shown,
            stored: file.crc32,
            computed,
        });
    }
    if let Some(check) = file.record.out_of_bounds(world) {
        return Err(RecordError::OutOfBounds { path: shown, check });
    }
    Ok(Some(file.record))
}

/// Replaces the record of `instance`, stamped with the time now (written aside,
/// then renamed: a reader never sees half a record).
pub fn write(instance: &str, record: &StanceRecord) -> Result<(), StateDirError> {
    let mut record = *record;
    record.written_unix_s = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let file = RecordFile {
        crc32: crc_of(&record),
        record,
    };
    let text = serde_json::to_string(&file).expect("a record serialises");
    StateDir::open()?.replace(&name(instance), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup(n: u64) -> SetupFingerprints {
        SetupFingerprints {
            setup: n,
            arm: 1,
            world: 2,
        }
    }

    #[test]
    fn a_record_holds_only_with_the_backend_and_setup_it_was_made_with() {
        let stance = Stance {
            support: ArmEnd::End1,
            support_base: 2,
            support_roll: 0.7,
            swing_base: None,
        };
        let record = StanceRecord::of(stance, 41, &setup(5));
        assert_eq!(record.valid_for(41, &setup(5)), Some(stance));
        assert_eq!(record.valid_for(42, &setup(5)), None, "another backend");
        assert_eq!(
            record.valid_for(41, &setup(6)),
            None,
            "another arm or world"
        );
        assert_eq!(record.valid_for(0, &setup(5)), None, "an unnamed backend");
    }

    fn world() -> World {
        World::preset("default").unwrap()
    }

    #[test]
    fn a_written_record_reads_back_and_a_changed_one_is_refused_naming_the_check() {
        let instance = format!("stance-record-test-{}", std::process::id());
        let record = StanceRecord::of(
            Stance {
                support: ArmEnd::End0,
                support_base: 1,
                support_roll: -0.25,
                swing_base: Some(0),
            },
            9,
            &setup(3),
        );
        write(&instance, &record).unwrap();
        let back = read(&instance, &world()).unwrap().expect("a record");
        assert!(back.written_unix_s > 0);
        assert_eq!(
            StanceRecord {
                written_unix_s: 0,
                ..back
            },
            record
        );
        assert!(
            back.adoption()
                .starts_with("stance adopted from the record of 20"),
            "{}",
            back.adoption()
        );

        let text = std::fs::read_to_string(path(&instance)).unwrap();
        let tampered = text.replace("-0.25", "0.75");
        assert_ne!(tampered, text);
        std::fs::write(path(&instance), tampered).unwrap();
        let e = read(&instance, &world()).unwrap_err();
        assert!(matches!(e, RecordError::Checksum { .. }), "{e}");
        assert!(
            e.to_string()
                .contains(&path(&instance).display().to_string()),
            "{e}"
        );

        std::fs::write(path(&instance), "not json").unwrap();
        assert!(matches!(
            read(&instance, &world()),
            Err(RecordError::Malformed { .. })
        ));
        std::fs::remove_file(path(&instance)).unwrap();
        assert!(read(&instance, &world()).unwrap().is_none());
    }

    #[test]
    fn values_outside_their_bounds_are_named() {
        let good = StanceRecord::of(
            Stance {
                support: ArmEnd::End0,
                support_base: 1,
                support_roll: 3.5,
                swing_base: None,
            },
            9,
            &setup(3),
        );
        assert!(
            (good.support_roll - (3.5 - 2.0 * PI)).abs() < 1e-12,
            "wrapped on the way in"
        );
        assert_eq!(good.out_of_bounds(&world()), None);
        let bad = |f: &dyn Fn(&mut StanceRecord)| {
            let mut r = good;
            f(&mut r);
            r.out_of_bounds(&world()).expect("out of bounds")
        };
        assert!(bad(&|r| r.support_roll = 1e308).contains("support_roll"));
        assert!(bad(&|r| r.support_roll = f64::NAN).contains("support_roll"));
        assert!(bad(&|r| r.support_roll = 3.2).contains("[-pi, pi]"));
        assert!(bad(&|r| r.support_base = 99).contains("support_base 99"));
        assert!(bad(&|r| r.swing_base = Some(99)).contains("swing_base 99"));
        assert!(bad(&|r| r.support_end = 2).contains("support_end"));
    }
}
