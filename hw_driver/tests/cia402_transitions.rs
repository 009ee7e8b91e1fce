//! The CiA 402 power state machine: every legal commanded transition, every
//! other (state, command) pair ignored, the fault-reset edge, the statusword.
use inchworm_hw::bus::cia402_state::{
    ALL_POWER_STATES, CW_FAULT_RESET, FAULT_RESET_CONTROLWORD, SW_REMOTE, SW_TARGET_REACHED,
};
use inchworm_hw::{Command, PowerState};
use PowerState::*;

const COMMANDS: [Command; 5] = [
    Command::Shutdown,
    Command::SwitchOn,
    Command::EnableOperation,
    Command::DisableVoltage,
    Command::QuickStop,
];

/// (profile transition number, from, command, to).
const LEGAL: [(u8, PowerState, Command, PowerState); 15] = [
    (2, SwitchOnDisabled, Command::Shutdown, ReadyToSwitchOn),
    (3, ReadyToSwitchOn, Command::SwitchOn, SwitchedOn),
    (3, ReadyToSwitchOn, Command::EnableOperation, SwitchedOn),
    (4, SwitchedOn, Command::EnableOperation, OperationEnabled),
    (5, OperationEnabled, Command::SwitchOn, SwitchedOn),
    (6, SwitchedOn, Command::Shutdown, ReadyToSwitchOn),
    (
        7,
        ReadyToSwitchOn,
        Command::DisableVoltage,
        SwitchOnDisabled,
    ),
    (7, ReadyToSwitchOn, Command::QuickStop, SwitchOnDisabled),
    (8, OperationEnabled, Command::Shutdown, ReadyToSwitchOn),
    (
        9,
        OperationEnabled,
        Command::DisableVoltage,
        SwitchOnDisabled,
    ),
    (10, SwitchedOn, Command::DisableVoltage, SwitchOnDisabled),
    (10, SwitchedOn, Command::QuickStop, SwitchOnDisabled),
    (11, OperationEnabled, Command::QuickStop, QuickStopActive),
    (
        12,
        QuickStopActive,
        Command::DisableVoltage,
        SwitchOnDisabled,
    ),
    (
        16,
        QuickStopActive,
        Command::EnableOperation,
        OperationEnabled,
    ),
];

#[test]
fn every_legal_transition_happens_by_its_command() {
    for (number, from, command, to) in LEGAL {
        assert_eq!(
            from.next(0, command.controlword()),
            to,
            "transition {number}: {from} --{command:?}--> {to}"
        );
    }
}

#[test]
fn every_other_command_is_ignored() {
    let mut ignored = 0;
    for from in ALL_POWER_STATES {
        for command in COMMANDS {
            if LEGAL.iter().any(|(_, f, c, _)| *f == from && *c == command) {
                continue;
            }
            assert_eq!(
                from.next(0, command.controlword()),
                from,
                "{command:?} is not a transition from {from}: the drive ignores it"
            );
            ignored += 1;
        }
    }
    // 8 states x 5 commands, less the 15 legal pairs.
    assert_eq!(ignored, 40 - LEGAL.len());
}

#[test]
fn a_sample_of_illegal_jumps_is_ignored() {
    // The classic mistakes of a master: enabling straight from switch on
    // disabled, switching on before shutdown, leaving fault without a reset.
    assert_eq!(
        SwitchOnDisabled.next(0, Command::EnableOperation.controlword()),
        SwitchOnDisabled
    );
    assert_eq!(
        SwitchOnDisabled.next(0, Command::SwitchOn.controlword()),
        SwitchOnDisabled
    );
    assert_eq!(Fault.next(0, Command::EnableOperation.controlword()), Fault);
    assert_eq!(Fault.next(0, Command::Shutdown.controlword()), Fault);
    assert_eq!(
        NotReadyToSwitchOn.next(0, Command::Shutdown.controlword()),
        NotReadyToSwitchOn
    );
    assert_eq!(
        FaultReactionActive.next(0, FAULT_RESET_CONTROLWORD),
        FaultReactionActive,
        "a fault reset during the fault reaction is ignored"
    );
}

#[test]
fn fault_reset_acts_on_the_rising_edge_of_bit_7_only() {
    assert_eq!(Fault.next(0, FAULT_RESET_CONTROLWORD), SwitchOnDisabled);
    assert_eq!(
        Fault.next(FAULT_RESET_CONTROLWORD, FAULT_RESET_CONTROLWORD),
        Fault,
        "bit 7 held high is not a new reset"
    );
    assert_eq!(
        Fault.next(0, Command::EnableOperation.controlword() | CW_FAULT_RESET),
        SwitchOnDisabled,
        "the edge resets whatever bits 0..3 say"
    );
    for from in ALL_POWER_STATES.into_iter().filter(|s| *s != Fault) {
        for command in COMMANDS {
            assert_eq!(
                from.next(0, command.controlword() | CW_FAULT_RESET),
                from.next(0, command.controlword()),
                "bit 7 changes nothing outside fault ({from}, {command:?})"
            );
        }
    }
}

#[test]
fn bits_outside_the_command_do_not_change_it() {
    for command in COMMANDS {
        // Bits 4..6 (operation mode specific), 8 (halt), 9..15.
        let noisy = command.controlword() | 0b0111_0000 | 0xFF00;
        assert_eq!(Command::from_controlword(noisy), command);
    }
}

#[test]
fn the_statusword_encodes_every_state_and_decodes_back() {
    for state in ALL_POWER_STATES {
        let word = state.statusword_bits();
        assert_eq!(
            PowerState::from_statusword(word),
            state,
            "{state}: 0x{word:04X}"
        );
        let with_extras = word | SW_REMOTE | SW_TARGET_REACHED;
        assert_eq!(
            PowerState::from_statusword(with_extras),
            state,
            "bits 9 and 10 do not change {state}"
        );
    }
    // The profile's values for the usual states.
    assert_eq!(SwitchOnDisabled.statusword_bits() & 0x4F, 0x40);
    assert_eq!(ReadyToSwitchOn.statusword_bits() & 0x6F, 0x21);
    assert_eq!(SwitchedOn.statusword_bits() & 0x6F, 0x23);
    assert_eq!(OperationEnabled.statusword_bits() & 0x6F, 0x27);
    assert_eq!(QuickStopActive.statusword_bits() & 0x6F, 0x07);
    assert_eq!(FaultReactionActive.statusword_bits() & 0x4F, 0x0F);
    assert_eq!(Fault.statusword_bits() & 0x4F, 0x08);
}

#[test]
fn the_masters_enable_steps_reach_operation_enabled_from_every_state() {
    use inchworm_hw::bus::cia402_state::enable_step;
    for start in ALL_POWER_STATES {
        let mut state = start;
        let mut previous = 0u16;
        let mut steps = 0;
        while state != OperationEnabled {
            let word = enable_step(state, previous);
            let next = state.next(previous, word);
            // The drive makes the uncommanded transitions itself.
            state = match next {
                NotReadyToSwitchOn => SwitchOnDisabled,
                FaultReactionActive => Fault,
                other => other,
            };
            previous = word;
            steps += 1;
            assert!(steps <= 8, "stuck from {start} at {state}");
        }
    }
}
