//! The process image: what the master and the devices exchange once per bus
//! cycle. Outputs travel master to device, inputs device to master; the
//! layout is the stub's fixed PDO mapping (seven drives, then two magnet
//! controllers).
use inchworm_kinematics::JOINTS;

/// Arm ends, each with one magnet controller.
pub const ENDS: usize = 2;

/// One drive's outputs (RxPDO): 0x6040, 0x6060, 0x607A.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriveOutputs {
    /// 0x6040 controlword.
    pub controlword: u16,
    /// 0x6060 modes of operation.
    pub mode: i8,
    /// 0x607A target position (counts).
    pub target_position: i32,
    /// 0x60FE:01 digital outputs, bit 0: engage the joint's holding brake.
    pub brake: bool,
}

/// One drive's inputs (TxPDO): 0x6041, 0x6061, 0x6064, 0x606C, 0x603F.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriveInputs {
    /// 0x6041 statusword.
    pub statusword: u16,
    /// 0x6061 modes of operation display.
    pub mode_display: i8,
    /// 0x6064 position actual value (counts).
    pub position_actual: i32,
    /// 0x606C velocity actual value (counts/s).
    pub velocity_actual: i32,
    /// 0x603F error code (0: none).
    pub error_code: u16,
}

/// One magnet controller's digital output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MagnetOutputs {
    /// The coil is energised.
    pub coil: bool,
}

/// One magnet controller's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MagnetInputs {
    /// The latch sensor (raw: the master debounces it).
    pub latch_sensor: bool,
    /// Coil current (mA).
    pub coil_current_ma: u16,
}

/// The safety inputs: the emergency-stop button, wired to input bit 1 of end 0's
/// magnet IO module (a real cell wires it to a safety relay as well).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SafetyInputs {
    /// The emergency-stop button is pressed.
    pub estop_pressed: bool,
}

/// The whole image, as the master holds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ProcessImage {
    /// Per joint, model numbering.
    pub drive_outputs: [DriveOutputs; JOINTS],
    /// Per joint, model numbering; valid after a cycle with the full working counter.
    pub drive_inputs: [DriveInputs; JOINTS],
    /// Per end (index 0 = end 0).
    pub magnet_outputs: [MagnetOutputs; ENDS],
    /// Per end; valid after a cycle with the full working counter.
    pub magnet_inputs: [MagnetInputs; ENDS],
    /// Valid after a cycle with the full working counter.
    pub safety_inputs: SafetyInputs,
}
