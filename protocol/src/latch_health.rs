//! Each end's newest latch, on the wire in [`crate::Status`]: how long it took to
//! confirm, and what its hold test pulled, loaded and concluded (issue 16, latch health).
use crate::payload::Name;
use crate::wire_enum::UnknownCode;
use iceoryx2::prelude::*;

crate::wire_enum! {
    /// What the hold test of a latch concluded.
    pub enum HoldTestResult ("hold test result") {
        /// No test (none yet, or the latch ended before one ran).
        None = 0 => "none",
        /// The latch held under the pull: the old support could let go.
        Passed = 1 => "passed",
        /// The latch let go under the pull: the goal ended, the old support kept.
        Failed = 2 => "failed",
        /// The coil current fell below its holding threshold (the backend's
        /// `magnet_on` went off) during the test: the goal ended, the old support kept.
        CoilLow = 3 => "coil-low",
    }
}

/// One end's newest latch.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct LatchHealth {
    /// From the magnet energised to the sensor's confirmation (s).
    pub time_to_latch_s: f64,
    /// The hold test's pull of the setpoint (m), and the largest load on the latch
    /// the measured joint efforts told (N, N m; 0 from a backend without efforts).
    pub hold_pull_m: f64,
    pub hold_force_n: f64,
    pub hold_torque_nm: f64,
    /// The coil current when the sensor confirmed, and the lowest during the hold test
    /// (mA; 0 from a backend that senses no current).
    pub coil_current_ma: f64,
    pub hold_coil_min_ma: f64,
    /// Latches this end made since the daemon started.
    pub latches: u32,
    /// The base of the newest latch (-1: none yet), and its name.
    pub base: i32,
    pub base_name: Name,
    /// A [`HoldTestResult`] as u8.
    pub hold_result: u8,
    pub _pad: [u8; 3],
}

impl LatchHealth {
    /// No latch yet.
    pub const fn none() -> LatchHealth {
        LatchHealth {
            time_to_latch_s: 0.0,
            hold_pull_m: 0.0,
            hold_force_n: 0.0,
            hold_torque_nm: 0.0,
            coil_current_ma: 0.0,
            hold_coil_min_ma: 0.0,
            latches: 0,
            base: -1,
            base_name: Name::empty(),
            hold_result: HoldTestResult::None as u8,
            _pad: [0; 3],
        }
    }

    /// The hold test's result; an unknown byte is an error.
    pub fn hold_result(&self) -> Result<HoldTestResult, UnknownCode> {
        HoldTestResult::try_from(self.hold_result)
    }
}
