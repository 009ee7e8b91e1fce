//! The CiA 402 objects the stub uses, by index, and the setup a master
//! writes to each drive (over the mailbox, SDO) before cyclic operation.
//!
//! Cyclic objects (in the process image, [`crate::bus::process_image`]):
//! - outputs: controlword 0x6040 (UINT16), modes of operation 0x6060
//!   (INT8), target position 0x607A (INT32 counts);
//! - inputs: statusword 0x6041 (UINT16), modes of operation display 0x6061
//!   (INT8), position actual 0x6064 (INT32 counts), velocity actual 0x606C
//!   (INT32 counts/s), error code 0x603F (UINT16).
//!
//! Setup objects ([`DriveSetup`]): 0x6060 mode, 0x6065 following error
//! window (UINT32 counts), 0x6066 following error time out (UINT16 ms),
//! 0x60C2 interpolation time period (the cycle, in µs here).

/// Controlword.
pub const CONTROLWORD: u16 = 0x6040;
/// Statusword.
pub const STATUSWORD: u16 = 0x6041;
/// Modes of operation.
pub const MODES_OF_OPERATION: u16 = 0x6060;
/// Modes of operation display.
pub const MODES_OF_OPERATION_DISPLAY: u16 = 0x6061;
/// Position actual value.
pub const POSITION_ACTUAL: u16 = 0x6064;
/// Following error window.
pub const FOLLOWING_ERROR_WINDOW: u16 = 0x6065;
/// Following error time out.
pub const FOLLOWING_ERROR_TIMEOUT: u16 = 0x6066;
/// Velocity actual value.
pub const VELOCITY_ACTUAL: u16 = 0x606C;
/// Target position.
pub const TARGET_POSITION: u16 = 0x607A;
/// Error code.
pub const ERROR_CODE: u16 = 0x603F;
/// Interpolation time period.
pub const INTERPOLATION_TIME_PERIOD: u16 = 0x60C2;

/// Mode 8: cyclic synchronous position.
pub const MODE_CYCLIC_SYNCHRONOUS_POSITION: i8 = 8;

/// Error code 0x8611: following error (CiA 402).
pub const ERROR_FOLLOWING: u16 = 0x8611;
/// Error code 0xFF01: manufacturer specific, the stub's injected drive fault.
pub const ERROR_INJECTED: u16 = 0xFF01;

/// What a master writes to one drive before cyclic operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveSetup {
    /// 0x6060: the mode of operation (8, cyclic synchronous position).
    pub mode: i8,
    /// 0x6065: largest |target - actual| tolerated (counts).
    pub following_window_counts: u32,
    /// 0x6066: how long beyond the window before the drive faults (ms).
    pub following_timeout_ms: u16,
    /// 0x60C2: the interpolation period, the bus cycle (µs).
    pub interpolation_period_us: u32,
}

/// One object written over the mailbox, as a real master sends it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdoWrite {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub sub_index: u8,
    /// The value, widened.
    pub value: i64,
}

impl DriveSetup {
    /// The writes of this setup in the order a master sends them.
    pub fn sdo_writes(&self) -> [SdoWrite; 4] {
        let write = |index, value| SdoWrite {
            index,
            sub_index: 0,
            value,
        };
        [
            write(MODES_OF_OPERATION, i64::from(self.mode)),
            write(
                FOLLOWING_ERROR_WINDOW,
                i64::from(self.following_window_counts),
            ),
            write(
                FOLLOWING_ERROR_TIMEOUT,
                i64::from(self.following_timeout_ms),
            ),
            write(
                INTERPOLATION_TIME_PERIOD,
                i64::from(self.interpolation_period_us),
            ),
        ]
    }
}
