//! Joint drives on the wire: what a backend with CiA 402 drives reports of
//! each (its power state, error code 0x603F, following error), carried in
//! [`crate::Feedback`] and passed on in [`crate::Status`]. A backend without
//! drives (a simulator) reports none: `count` 0.
use crate::payload::JOINTS;
use crate::wire_enum::UnknownCode;
use iceoryx2::prelude::*;

crate::wire_enum! {
    /// The eight states of the CiA 402 power state machine, as wire codes, with the
    /// profile's name of each.
    pub enum DriveState ("drive state") {
        NotReadyToSwitchOn = 1 => "not ready to switch on",
        SwitchOnDisabled = 2 => "switch on disabled",
        ReadyToSwitchOn = 3 => "ready to switch on",
        SwitchedOn = 4 => "switched on",
        OperationEnabled = 5 => "operation enabled",
        QuickStopActive = 6 => "quick stop active",
        FaultReactionActive = 7 => "fault reaction active",
        Fault = 8 => "fault",
    }
}

/// One drive as its backend last saw it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct DriveReport {
    /// Target minus actual position (rad of joint motion).
    pub following_error_rad: f64,
    /// The drive's error code (0x603F); 0 when none.
    pub error_code: u16,
    /// A [`DriveState`] as u8.
    pub state: u8,
    pub _pad: [u8; 5],
}

impl DriveReport {
    pub fn new(state: DriveState, error_code: u16, following_error_rad: f64) -> DriveReport {
        DriveReport {
            following_error_rad,
            error_code,
            state: state as u8,
            _pad: [0; 5],
        }
    }
    /// The state; an unknown byte is an error.
    pub fn state(&self) -> Result<DriveState, UnknownCode> {
        DriveState::try_from(self.state)
    }
}

/// The drives a backend reports: none (`count` 0) or one per joint
/// (`count` [`JOINTS`], model numbering).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct DriveReports {
    /// 0 (the backend has no drives) or [`JOINTS`].
    pub count: u8,
    pub _pad: [u8; 7],
    pub drives: [DriveReport; JOINTS],
}

/// Drive reports that cannot be read.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DriveReportError {
    #[error("drive count {count} is neither 0 nor {JOINTS}")]
    Count { count: u8 },
    #[error("drive of joint {joint}: {source}")]
    State {
        /// 1-based joint.
        joint: usize,
        source: UnknownCode,
    },
    #[error("drive of joint {joint}: following error {value} is not finite")]
    NotFinite {
        /// 1-based joint.
        joint: usize,
        value: f64,
    },
}

impl DriveReports {
    /// No drives: what a backend without them sends.
    pub const fn none() -> DriveReports {
        DriveReports {
            count: 0,
            _pad: [0; 7],
            drives: [DriveReport {
                following_error_rad: 0.0,
                error_code: 0,
                state: 0,
                _pad: [0; 5],
            }; JOINTS],
        }
    }

    /// One report per joint.
    pub fn of(drives: [DriveReport; JOINTS]) -> DriveReports {
        DriveReports {
            count: JOINTS as u8,
            _pad: [0; 7],
            drives,
        }
    }

    /// The reports, `None` when the backend has no drives; a count other than 0 or
    /// [`JOINTS`], an unknown state or a non-finite following error is an error.
    pub fn reports(&self) -> Result<Option<&[DriveReport; JOINTS]>, DriveReportError> {
        match self.count {
            0 => Ok(None),
            c if c as usize == JOINTS => {
                for (j, d) in self.drives.iter().enumerate() {
                    d.state().map_err(|source| DriveReportError::State {
                        joint: j + 1,
                        source,
                    })?;
                    if !d.following_error_rad.is_finite() {
                        return Err(DriveReportError::NotFinite {
                            joint: j + 1,
                            value: d.following_error_rad,
                        });
                    }
                }
                Ok(Some(&self.drives))
            }
            count => Err(DriveReportError::Count { count }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_drives_reads_as_none_and_seven_as_seven() {
        assert_eq!(DriveReports::none().reports(), Ok(None));
        let one = DriveReport::new(DriveState::Fault, 0xFF01, 0.25);
        let all = DriveReports::of([one; JOINTS]);
        let got = all.reports().unwrap().unwrap();
        assert_eq!(got[6].state(), Ok(DriveState::Fault));
        assert_eq!(got[6].error_code, 0xFF01);
    }

    #[test]
    fn a_wrong_count_an_unknown_state_or_a_nan_is_refused_naming_the_joint() {
        let mut r = DriveReports::of([DriveReport::new(DriveState::SwitchedOn, 0, 0.0); JOINTS]);
        r.count = 3;
        assert_eq!(r.reports(), Err(DriveReportError::Count { count: 3 }));
        r.count = JOINTS as u8;
        r.drives[2].state = 9;
        assert_eq!(
            r.reports().unwrap_err().to_string(),
            "drive of joint 3: drive state code 9 is unknown"
        );
        r.drives[2].state = 5;
        r.drives[4].following_error_rad = f64::NAN;
        assert!(matches!(
            r.reports(),
            Err(DriveReportError::NotFinite { joint: 5, .. })
        ));
    }
}
