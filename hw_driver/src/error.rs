//! Errors of the hardware-driver stub. Variants carry named fields saying
//! what was wrong; the text is for the person reading it.
use crate::bus::cia402_state::PowerState;
use crate::bus::cycle_time::accepted_micros;
use thiserror::Error;

fn accepted_list() -> String {
    accepted_micros()
        .map(|us| us.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A bus cycle time that CSP drives cannot run.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum CycleTimeError {
    /// Not 125 µs times a power of two (up to 8 ms).
    #[error(
        "cycle time {micros} us is not 125 us times a power of two; accepted: {} us",
        accepted_list()
    )]
    NotPowerOfTwo {
        /// The value asked for (µs).
        micros: u32,
    },
    /// Not a whole number of microseconds.
    #[error(
        "cycle time `{text}` is not a whole number of microseconds; accepted: {} us",
        accepted_list()
    )]
    NotANumber {
        /// The text given.
        text: String,
    },
}

/// A bus operation that failed.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum BusError {
    /// A joint index outside the seven drives.
    #[error("no drive for joint index {joint} on the bus (7 drives: 0..=6)")]
    NoSuchDrive {
        /// The index asked for.
        joint: usize,
    },
    /// A mailbox (SDO) write was refused by the device.
    #[error(
        "drive of joint {joint} refused SDO write 0x{index:04X}:{sub_index} = {value}: {reason}"
    )]
    SdoRefused {
        /// Joint (model numbering, 0 = joint 1).
        joint: usize,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// The value written.
        value: i64,
        /// What the device said.
        reason: &'static str,
    },
    /// The EtherCAT master failed at a step of bringing the network up or of a
    /// mailbox transfer (feature `ethercrab`).
    #[error("EtherCAT master: {step}: {reason}")]
    Master {
        /// What it was doing.
        step: &'static str,
        /// The master's error, as it says it.
        reason: String,
    },
    /// The network holds other devices than the arm's (feature `ethercrab`).
    #[error("EtherCAT network has {found} devices, expected {expected} (7 drives, then 2 magnet IO modules)")]
    Devices {
        /// Devices found.
        found: usize,
        /// Devices the arm has.
        expected: usize,
    },
}

/// Why the driver could not do what it was asked.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DriverError {
    /// The bus refused a setup write.
    #[error("configure: {source}")]
    Setup {
        /// The bus error.
        #[source]
        source: BusError,
    },
    /// A drive did not reach operation enabled in time.
    #[error("drive of joint {} did not reach operation enabled within {cycles} bus cycles: it stays in `{state}` (error code 0x{error_code:04X})", joint + 1)]
    EnableTimeout {
        /// Joint (model numbering, 0 = joint 1).
        joint: usize,
        /// The state it was left in.
        state: PowerState,
        /// Its error code.
        error_code: u16,
        /// How many cycles the sequence ran.
        cycles: u32,
    },
    /// The bus lost every frame of the enable sequence.
    #[error("the bus answered none of the {cycles} cycles of the enable sequence")]
    BusSilent {
        /// How many cycles the sequence ran.
        cycles: u32,
    },
}

/// A `--inject` specification that cannot be read.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum InjectSpecError {
    /// The kind before the colon is not known.
    #[error("unknown fault kind `{kind}` in `{spec}`; known: drive-fault, frame-loss, encoder-stuck, latch-sensor-dead, drive-stuck")]
    UnknownKind {
        /// The whole spec.
        spec: String,
        /// The kind given.
        kind: String,
    },
    /// A `key=value` pair is missing, malformed or not one the kind takes.
    #[error("`{spec}`: {problem}")]
    BadParameter {
        /// The whole spec.
        spec: String,
        /// What is wrong, naming the key and value.
        problem: String,
    },
}
