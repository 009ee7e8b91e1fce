//! The daemon's newest stance per instance, kept beside the instance's lock in the
//! temp dir, so that a restarted daemon can take back an arm that stands on one end
//! anywhere in the station. The backend reports which end is latched to which base
//! and the joints, but not the support end's roll about its base axis: that comes
//! from here, and only while the backend that the record was made with still runs
//! (same incarnation, same arm and world). The command thread writes it whenever the
//! stance changes (never the loop); armd reads it once, before the loop starts.
use crate::supervision::SetupFingerprints;
use inchworm_kinematics::ArmEnd;
use inchworm_planner::stance::Stance;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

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
    pub support_roll: f64,
    pub swing_base: Option<usize>,
}

impl StanceRecord {
    pub fn of(stance: Stance, backend_incarnation: u64, setup: &SetupFingerprints) -> StanceRecord {
        StanceRecord {
            backend_incarnation,
            setup_fingerprint: setup.setup,
            support_end: stance.support.index() as u8,
            support_base: stance.support_base,
            support_roll: stance.support_roll,
            swing_base: stance.swing_base,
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
}

/// Where the record of `instance` is kept.
pub fn path(instance: &str) -> PathBuf {
    std::env::temp_dir()
        .join("inchworm")
        .join(format!("{instance}.stance.json"))
}

/// The record an earlier daemon of `instance` left, if there is one that reads.
pub fn read(instance: &str) -> Option<StanceRecord> {
    let text = std::fs::read_to_string(path(instance)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Replaces the record of `instance` (written aside, then renamed: a reader never
/// sees half a record).
pub fn write(instance: &str, record: &StanceRecord) -> std::io::Result<()> {
    let path = path(instance);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let aside = path.with_extension("json.new");
    let text = serde_json::to_string(record).map_err(std::io::Error::other)?;
    std::fs::write(&aside, text)?;
    std::fs::rename(&aside, &path)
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

    #[test]
    fn a_written_record_reads_back() {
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
        assert_eq!(read(&instance), Some(record));
        std::fs::write(path(&instance), "not json").unwrap();
        assert_eq!(read(&instance), None);
        let _ = std::fs::remove_file(path(&instance));
    }
}
