//! The CiA 402 power state machine (IEC 61800-7-201): its eight states, the
//! controlword commands that move between them, and the statusword that
//! reports them.
//!
//! One function, [`PowerState::next`], is the drive's transition table; a
//! command that is not a legal transition from the present state returns the
//! state unchanged, as a real drive ignores it. Fault reset acts on the
//! rising edge of controlword bit 7 only, so the drive needs the previous
//! controlword too.
//!
//! Transitions (numbers as in the profile):
//! - 2, 6, 8: shutdown to ready to switch on (from switch on disabled,
//!   switched on, operation enabled);
//! - 3: switch on, ready to switch on to switched on;
//! - 4: enable operation, switched on to operation enabled (from ready to
//!   switch on, the enable-operation pattern also contains switch on, so it
//!   takes transition 3 first, as drives do);
//! - 5: disable operation, operation enabled to switched on (the same bit
//!   pattern as switch on);
//! - 7, 9, 10, 12: disable voltage to switch on disabled (from ready to
//!   switch on, operation enabled, switched on, quick stop active);
//! - 7, 10: quick stop from ready to switch on or switched on to switch on
//!   disabled; 11: quick stop from operation enabled to quick stop active;
//! - 16: enable operation from quick stop active back to operation enabled
//!   (quick stop option code 5 to 8: the drive stays in quick stop active
//!   after stopping);
//! - 15: fault reset (rising edge of bit 7), fault to switch on disabled.
//!
//! Transitions 0, 1 (power on, self-test done), 13 (a fault occurs) and 14
//! (fault reaction done) are not commanded; the drive model makes them.

use inchworm_protocol::DriveState;

/// The eight states of the CiA 402 power state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PowerState {
    /// Power on, self-test running; no command is accepted.
    NotReadyToSwitchOn,
    /// Initialised; the power stage may not be switched on.
    SwitchOnDisabled,
    /// Waiting for switch on.
    ReadyToSwitchOn,
    /// Power stage on, no torque.
    SwitchedOn,
    /// Torque on, following the target.
    OperationEnabled,
    /// Stopped by a quick stop, torque on, target ignored.
    QuickStopActive,
    /// A fault occurred; the drive is stopping.
    FaultReactionActive,
    /// Stopped by a fault, power stage off.
    Fault,
}

/// Every state, for tests and tables.
pub const ALL_POWER_STATES: [PowerState; 8] = [
    PowerState::NotReadyToSwitchOn,
    PowerState::SwitchOnDisabled,
    PowerState::ReadyToSwitchOn,
    PowerState::SwitchedOn,
    PowerState::OperationEnabled,
    PowerState::QuickStopActive,
    PowerState::FaultReactionActive,
    PowerState::Fault,
];

/// A controlword command of the device control function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `0b0110` in bits 0..3 (bit 3 ignored): transitions 2, 6, 8.
    Shutdown,
    /// `0b0111`: switch on (3) or, from operation enabled, disable operation (5).
    SwitchOn,
    /// `0b1111`: enable operation (4, 16).
    EnableOperation,
    /// Bit 1 clear: transitions 7, 9, 10, 12.
    DisableVoltage,
    /// Bit 1 set, bit 2 clear: transitions 7, 10, 11.
    QuickStop,
}

/// Controlword bit 0: switch on.
pub const CW_SWITCH_ON: u16 = 1 << 0;
/// Controlword bit 1: enable voltage.
pub const CW_ENABLE_VOLTAGE: u16 = 1 << 1;
/// Controlword bit 2: quick stop (active low).
pub const CW_QUICK_STOP: u16 = 1 << 2;
/// Controlword bit 3: enable operation.
pub const CW_ENABLE_OPERATION: u16 = 1 << 3;
/// Controlword bit 7: fault reset (rising edge).
pub const CW_FAULT_RESET: u16 = 1 << 7;

impl Command {
    /// The controlword a master writes for this command.
    pub fn controlword(self) -> u16 {
        match self {
            Command::Shutdown => CW_ENABLE_VOLTAGE | CW_QUICK_STOP,
            Command::SwitchOn => CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP,
            Command::EnableOperation => {
                CW_SWITCH_ON | CW_ENABLE_VOLTAGE | CW_QUICK_STOP | CW_ENABLE_OPERATION
            }
            Command::DisableVoltage => 0,
            Command::QuickStop => CW_ENABLE_VOLTAGE,
        }
    }

    /// The command bits 0..3 of `controlword` encode (bit 7 is separate).
    pub fn from_controlword(controlword: u16) -> Command {
        if controlword & CW_ENABLE_VOLTAGE == 0 {
            Command::DisableVoltage
        } else if controlword & CW_QUICK_STOP == 0 {
            Command::QuickStop
        } else if controlword & CW_SWITCH_ON == 0 {
            Command::Shutdown
        } else if controlword & CW_ENABLE_OPERATION == 0 {
            Command::SwitchOn
        } else {
            Command::EnableOperation
        }
    }
}

/// The controlword that asks for a fault reset (bit 7; a drive acts on its
/// rising edge, so the master writes it after a word with bit 7 clear).
pub const FAULT_RESET_CONTROLWORD: u16 = CW_FAULT_RESET;

/// Statusword bits reported beside the state.
pub const SW_VOLTAGE_ENABLED: u16 = 1 << 4;
/// Statusword bit 9: remote (the drive takes commands from the bus).
pub const SW_REMOTE: u16 = 1 << 9;
/// Statusword bit 10: target reached.
pub const SW_TARGET_REACHED: u16 = 1 << 10;
/// Statusword bit 12 in cyclic synchronous position mode: the drive follows the target.
pub const SW_FOLLOWS_TARGET: u16 = 1 << 12;
/// Statusword bit 13 in cyclic synchronous position mode: following error.
pub const SW_FOLLOWING_ERROR: u16 = 1 << 13;

impl PowerState {
    /// The state after `controlword` arrives, with `previous_controlword` the
    /// word of the cycle before (for the fault-reset edge). Illegal commands
    /// leave the state as it is.
    pub fn next(self, previous_controlword: u16, controlword: u16) -> PowerState {
        use Command::*;
        use PowerState::*;
        let reset_edge =
            controlword & CW_FAULT_RESET != 0 && previous_controlword & CW_FAULT_RESET == 0;
        match (self, Command::from_controlword(controlword)) {
            (Fault, _) if reset_edge => SwitchOnDisabled,
            (SwitchOnDisabled, Shutdown) => ReadyToSwitchOn,
            (ReadyToSwitchOn, SwitchOn | EnableOperation) => SwitchedOn,
            (ReadyToSwitchOn, DisableVoltage | QuickStop) => SwitchOnDisabled,
            (SwitchedOn, EnableOperation) => OperationEnabled,
            (SwitchedOn, Shutdown) => ReadyToSwitchOn,
            (SwitchedOn, DisableVoltage | QuickStop) => SwitchOnDisabled,
            (OperationEnabled, SwitchOn) => SwitchedOn,
            (OperationEnabled, Shutdown) => ReadyToSwitchOn,
            (OperationEnabled, DisableVoltage) => SwitchOnDisabled,
            (OperationEnabled, QuickStop) => QuickStopActive,
            (QuickStopActive, DisableVoltage) => SwitchOnDisabled,
            (QuickStopActive, EnableOperation) => OperationEnabled,
            (state, _) => state,
        }
    }

    /// The state bits of the statusword (bits 0, 1, 2, 3, 5, 6), plus
    /// voltage enabled (bit 4) where the power stage has voltage.
    pub fn statusword_bits(self) -> u16 {
        match self {
            PowerState::NotReadyToSwitchOn => 0x0000,
            PowerState::SwitchOnDisabled => 0x0040,
            PowerState::ReadyToSwitchOn => 0x0021 | SW_VOLTAGE_ENABLED,
            PowerState::SwitchedOn => 0x0023 | SW_VOLTAGE_ENABLED,
            PowerState::OperationEnabled => 0x0027 | SW_VOLTAGE_ENABLED,
            PowerState::QuickStopActive => 0x0007 | SW_VOLTAGE_ENABLED,
            PowerState::FaultReactionActive => 0x000F | SW_VOLTAGE_ENABLED,
            PowerState::Fault => 0x0008,
        }
    }

    /// The state a statusword reports (the profile's masks: 0x4F for the
    /// states with bit 5 undefined, 0x6F for the others).
    pub fn from_statusword(statusword: u16) -> PowerState {
        match (statusword & 0x004F, statusword & 0x006F) {
            (0x0000, _) => PowerState::NotReadyToSwitchOn,
            (0x0040, _) => PowerState::SwitchOnDisabled,
            (0x000F, _) => PowerState::FaultReactionActive,
            (0x0008, _) => PowerState::Fault,
            (_, 0x0021) => PowerState::ReadyToSwitchOn,
            (_, 0x0023) => PowerState::SwitchedOn,
            (_, 0x0027) => PowerState::OperationEnabled,
            (_, 0x0007) => PowerState::QuickStopActive,
            // Any other pattern is not a state of the profile; the master
            // treats it as not ready (it will not enable from it).
            _ => PowerState::NotReadyToSwitchOn,
        }
    }

    /// The profile's name for the state, for people (the wire's names).
    pub fn name(self) -> &'static str {
        DriveState::from(self).name()
    }

    /// The drive is in the fault branch (reaction running or stopped).
    pub fn is_fault(self) -> bool {
        matches!(self, PowerState::FaultReactionActive | PowerState::Fault)
    }
}

impl From<PowerState> for DriveState {
    fn from(state: PowerState) -> DriveState {
        match state {
            PowerState::NotReadyToSwitchOn => DriveState::NotReadyToSwitchOn,
            PowerState::SwitchOnDisabled => DriveState::SwitchOnDisabled,
            PowerState::ReadyToSwitchOn => DriveState::ReadyToSwitchOn,
            PowerState::SwitchedOn => DriveState::SwitchedOn,
            PowerState::OperationEnabled => DriveState::OperationEnabled,
            PowerState::QuickStopActive => DriveState::QuickStopActive,
            PowerState::FaultReactionActive => DriveState::FaultReactionActive,
            PowerState::Fault => DriveState::Fault,
        }
    }
}

impl std::fmt::Display for PowerState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The command a master sends to bring a drive one step nearer to operation
/// enabled from `state`, and whether that word is a fault-reset request.
/// `previous_controlword` is what it sent last, so that a fault reset is a
/// rising edge: from fault the master alternates bit 7 clear and set.
pub fn enable_step(state: PowerState, previous_controlword: u16) -> u16 {
    match state {
        PowerState::Fault => {
            if previous_controlword & CW_FAULT_RESET == 0 {
                FAULT_RESET_CONTROLWORD
            } else {
                Command::DisableVoltage.controlword()
            }
        }
        // Not yet commandable (self-test, fault reaction): wait with voltage off.
        PowerState::NotReadyToSwitchOn | PowerState::FaultReactionActive => {
            Command::DisableVoltage.controlword()
        }
        PowerState::SwitchOnDisabled => Command::Shutdown.controlword(),
        PowerState::ReadyToSwitchOn => Command::SwitchOn.controlword(),
        PowerState::SwitchedOn | PowerState::OperationEnabled => {
            Command::EnableOperation.controlword()
        }
        // Leave the quick stop through switch on disabled, so that the
        // sequence always passes the target := actual steps.
        PowerState::QuickStopActive => Command::DisableVoltage.controlword(),
    }
}
