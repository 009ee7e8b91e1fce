//! One simulated CiA 402 servo drive: the device side of the bus.
//!
//! Per cycle, in this order:
//! 1. if the frame arrived, take its outputs (controlword, mode, target);
//!    the power state machine ([`PowerState::next`]) acts on the controlword;
//! 2. state transitions the drive makes itself: the self-test ends
//!    (not ready to switch on → switch on disabled), a fault occurs
//!    (→ fault reaction active), the fault reaction ends (→ fault);
//! 3. the motor moves: in operation enabled and mode 8 the position
//!    controller's demand is the target, otherwise the motor stands (held
//!    at the encoder's reading in quick stop, braked otherwise; the holding
//!    brake output, 0x60FE:01 bit 0, stands it in any state). The
//!    motor closes a first-order lag on the demand (time constant
//!    [`DriveModel::lag_time_constant_s`]) limited to the drive's speed, in
//!    whole counts, so the actual position lags the target;
//! 4. the following error |target − actual| is checked against the window
//!    (0x6065): beyond it for longer than the timeout (0x6066), the drive
//!    faults with error code 0x8611;
//! 5. the inputs (statusword, mode display, actual position and velocity,
//!    error code) are formed for the master.
//!
//! A missed frame leaves the last outputs in force (the drive holds the
//! last target; a real drive's sync-manager watchdog would also trip after
//! some 100 ms, which the master's frame-loss limit always precedes).
use crate::bus::cia402_state::{
    PowerState, SW_FOLLOWING_ERROR, SW_FOLLOWS_TARGET, SW_REMOTE, SW_TARGET_REACHED,
};
use crate::bus::cycle_time::CycleTime;
use crate::bus::object_dictionary::{
    DriveSetup, ERROR_FOLLOWING, MODE_CYCLIC_SYNCHRONOUS_POSITION,
};
use crate::bus::process_image::{DriveInputs, DriveOutputs};

/// The mechanics behind one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveModel {
    /// The fastest the motor turns the joint (counts/s).
    pub max_speed_counts_per_s: i64,
    /// Time constant of the position loop's lag (s).
    pub lag_time_constant_s: f64,
    /// Cycles of self-test after power on.
    pub self_test_cycles: u32,
}

impl DriveModel {
    /// Default lag: 2 ms.
    pub const DEFAULT_LAG_S: f64 = 0.002;
    /// Default self-test: 3 cycles.
    pub const DEFAULT_SELF_TEST_CYCLES: u32 = 3;
}

/// One drive.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoDrive {
    model: DriveModel,
    state: PowerState,
    self_test_left: u32,
    outputs: DriveOutputs,
    previous_controlword: u16,
    setup: Option<DriveSetup>,
    mode_display: i8,
    /// The motor's position (counts, the truth).
    position: i64,
    velocity: i32,
    error_code: u16,
    following_error_cycles: u32,
    following_error: bool,
    encoder_stuck_at: Option<i32>,
    pending_fault: Option<u16>,
    never_ready: bool,
}

impl ServoDrive {
    /// A drive just powered on with its motor at `position_counts`.
    pub fn powered_on(model: DriveModel, position_counts: i32) -> ServoDrive {
        ServoDrive {
            model,
            state: PowerState::NotReadyToSwitchOn,
            self_test_left: model.self_test_cycles,
            outputs: DriveOutputs::default(),
            previous_controlword: 0,
            setup: None,
            mode_display: 0,
            position: i64::from(position_counts),
            velocity: 0,
            error_code: 0,
            following_error_cycles: 0,
            following_error: false,
            encoder_stuck_at: None,
            pending_fault: None,
            never_ready: false,
        }
    }

    /// Take a setup written over the mailbox.
    pub fn write_setup(&mut self, setup: DriveSetup) {
        self.mode_display = setup.mode;
        self.outputs.mode = setup.mode;
        self.setup = Some(setup);
    }

    /// The power state.
    pub fn state(&self) -> PowerState {
        self.state
    }

    /// The holding brake is engaged (0x60FE:01 bit 0 as last received).
    pub fn brake_engaged(&self) -> bool {
        self.outputs.brake
    }

    /// The motor's true position (counts), whatever the encoder reads.
    pub fn true_position(&self) -> i64 {
        self.position
    }

    /// Fault injection: the drive faults with `error_code` on its next cycle.
    pub fn inject_fault(&mut self, error_code: u16) {
        self.pending_fault = Some(error_code);
    }

    /// Fault injection: the encoder reads what it reads now from here on.
    pub fn stick_encoder(&mut self) {
        self.encoder_stuck_at = Some(self.reading());
    }

    /// Fault injection: the self-test never ends (the drive stays not ready).
    pub fn never_become_ready(&mut self) {
        self.never_ready = true;
    }

    fn reading(&self) -> i32 {
        self.encoder_stuck_at.unwrap_or_else(|| {
            self.position
                .clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
        })
    }

    /// One bus cycle; `outputs` is `None` when the frame did not arrive.
    pub fn cycle(&mut self, outputs: Option<&DriveOutputs>, cycle: CycleTime) -> DriveInputs {
        if let Some(outputs) = outputs {
            self.outputs = *outputs;
            let before = self.state;
            self.state = self
                .state
                .next(self.previous_controlword, outputs.controlword);
            self.previous_controlword = outputs.controlword;
            if before == PowerState::Fault && self.state != PowerState::Fault {
                self.error_code = 0;
                self.following_error_cycles = 0;
                self.following_error = false;
            }
            self.mode_display = outputs.mode;
        }
        self.internal_transitions();
        self.move_motor(cycle);
        self.check_following_error(cycle);
        self.inputs()
    }

    fn internal_transitions(&mut self) {
        match self.state {
            PowerState::NotReadyToSwitchOn if !self.never_ready => {
                self.self_test_left = self.self_test_left.saturating_sub(1);
                if self.self_test_left == 0 {
                    self.state = PowerState::SwitchOnDisabled;
                }
            }
            PowerState::FaultReactionActive => self.state = PowerState::Fault,
            _ => {}
        }
        if let Some(code) = self.pending_fault.take() {
            self.enter_fault(code);
        }
    }

    fn enter_fault(&mut self, error_code: u16) {
        if !self.state.is_fault() {
            self.state = PowerState::FaultReactionActive;
        }
        self.error_code = error_code;
    }

    fn following(&self) -> bool {
        self.state == PowerState::OperationEnabled
            && self.mode_display == MODE_CYCLIC_SYNCHRONOUS_POSITION
    }

    fn move_motor(&mut self, cycle: CycleTime) {
        if !self.following() || self.outputs.brake {
            // Holding where the encoder reads (quick stop) or braked with the
            // power stage off: the motor does not move.
            self.velocity = 0;
            return;
        }
        // The position loop sees the encoder: a stuck encoder makes it push on.
        let error = i64::from(self.outputs.target_position) - i64::from(self.reading());
        let gain = 1.0 - (-cycle.seconds() / self.model.lag_time_constant_s).exp();
        let max_step = (self.model.max_speed_counts_per_s as f64 * cycle.seconds()).floor() as i64;
        let mut step = (error as f64 * gain).round() as i64;
        if step == 0 && error != 0 {
            step = error.signum();
        }
        let step = step.clamp(-max_step, max_step);
        self.position += step;
        let per_s = step as f64 / cycle.seconds();
        self.velocity = per_s
            .round()
            .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32;
    }

    fn check_following_error(&mut self, cycle: CycleTime) {
        let Some(setup) = self.setup else {
            return;
        };
        if !self.following() {
            self.following_error_cycles = 0;
            self.following_error = false;
            return;
        }
        let error = (i64::from(self.outputs.target_position) - i64::from(self.reading())).abs();
        if error <= i64::from(setup.following_window_counts) {
            self.following_error_cycles = 0;
            self.following_error = false;
            return;
        }
        self.following_error = true;
        self.following_error_cycles += 1;
        let beyond_ms = f64::from(self.following_error_cycles) * cycle.seconds() * 1e3;
        if beyond_ms > f64::from(setup.following_timeout_ms) {
            self.enter_fault(ERROR_FOLLOWING);
        }
    }

    /// The inputs the drive reports now.
    pub fn inputs(&self) -> DriveInputs {
        let mut statusword = self.state.statusword_bits() | SW_REMOTE;
        if self.following() {
            statusword |= SW_FOLLOWS_TARGET;
            if i64::from(self.outputs.target_position) == i64::from(self.reading()) {
                statusword |= SW_TARGET_REACHED;
            }
        }
        if self.following_error {
            statusword |= SW_FOLLOWING_ERROR;
        }
        DriveInputs {
            statusword,
            mode_display: self.mode_display,
            position_actual: self.reading(),
            velocity_actual: if self.encoder_stuck_at.is_some() {
                0
            } else {
                self.velocity
            },
            error_code: self.error_code,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::cia402_state::Command;

    fn model() -> DriveModel {
        DriveModel {
            max_speed_counts_per_s: 8_000_000,
            lag_time_constant_s: DriveModel::DEFAULT_LAG_S,
            self_test_cycles: 2,
        }
    }

    fn setup() -> DriveSetup {
        DriveSetup {
            mode: MODE_CYCLIC_SYNCHRONOUS_POSITION,
            following_window_counts: 50_000,
            following_timeout_ms: 10,
            interpolation_period_us: 1_000,
        }
    }

    fn outputs(command: Command, target: i32) -> DriveOutputs {
        DriveOutputs {
            controlword: command.controlword(),
            mode: MODE_CYCLIC_SYNCHRONOUS_POSITION,
            target_position: target,
            brake: false,
        }
    }

    fn enabled_drive(at: i32) -> ServoDrive {
        let mut drive = ServoDrive::powered_on(model(), at);
        drive.write_setup(setup());
        let cycle = CycleTime::DEFAULT;
        for command in [
            Command::DisableVoltage,
            Command::DisableVoltage,
            Command::Shutdown,
            Command::SwitchOn,
            Command::EnableOperation,
        ] {
            drive.cycle(Some(&outputs(command, at)), cycle);
        }
        assert_eq!(drive.state(), PowerState::OperationEnabled);
        drive
    }

    #[test]
    fn the_actual_position_lags_a_moving_target_and_never_exceeds_the_speed() {
        let mut drive = enabled_drive(0);
        let step_per_cycle = 5_000;
        let mut lag_seen = 0;
        for k in 1..=200 {
            let target = k * step_per_cycle;
            let before = drive.true_position();
            let inputs = drive.cycle(
                Some(&outputs(Command::EnableOperation, target)),
                CycleTime::DEFAULT,
            );
            let moved = drive.true_position() - before;
            assert!(moved <= 8_000, "moved {moved} counts in one cycle");
            assert!(i64::from(inputs.position_actual) <= i64::from(target));
            lag_seen = lag_seen.max(target - inputs.position_actual);
        }
        assert!(
            lag_seen > step_per_cycle,
            "the actual lags the target (lag {lag_seen})"
        );
        assert!(
            drive.state() == PowerState::OperationEnabled,
            "a lag inside the window is not a fault"
        );
    }

    #[test]
    fn a_following_error_beyond_window_and_timeout_faults_with_0x8611() {
        let mut drive = enabled_drive(0);
        drive.stick_encoder();
        let mut faulted_after = None;
        for k in 1..=100 {
            let inputs = drive.cycle(
                Some(&outputs(Command::EnableOperation, 100_000)),
                CycleTime::DEFAULT,
            );
            if PowerState::from_statusword(inputs.statusword).is_fault() {
                assert_eq!(inputs.error_code, ERROR_FOLLOWING);
                faulted_after = Some(k);
                break;
            }
            assert_ne!(
                inputs.statusword & SW_FOLLOWING_ERROR,
                0,
                "the error is flagged before the fault"
            );
        }
        let cycles = faulted_after.expect("the drive faults");
        assert_eq!(cycles, 11, "beyond a 10 ms timeout at 1 ms cycles");
    }

    #[test]
    fn a_fault_reset_clears_the_error_code() {
        let mut drive = enabled_drive(0);
        drive.inject_fault(0x1234);
        let inputs = drive.cycle(
            Some(&outputs(Command::EnableOperation, 0)),
            CycleTime::DEFAULT,
        );
        assert_eq!(inputs.error_code, 0x1234);
        drive.cycle(
            Some(&outputs(Command::DisableVoltage, 0)),
            CycleTime::DEFAULT,
        );
        assert_eq!(drive.state(), PowerState::Fault);
        let reset = DriveOutputs {
            controlword: crate::bus::cia402_state::FAULT_RESET_CONTROLWORD,
            ..outputs(Command::DisableVoltage, 0)
        };
        let inputs = drive.cycle(Some(&reset), CycleTime::DEFAULT);
        assert_eq!(
            PowerState::from_statusword(inputs.statusword),
            PowerState::SwitchOnDisabled
        );
        assert_eq!(inputs.error_code, 0);
    }

    #[test]
    fn a_missed_frame_keeps_the_last_target() {
        let mut drive = enabled_drive(0);
        drive.cycle(
            Some(&outputs(Command::EnableOperation, 3_000)),
            CycleTime::DEFAULT,
        );
        for _ in 0..50 {
            drive.cycle(None, CycleTime::DEFAULT);
        }
        assert_eq!(drive.true_position(), 3_000);
        assert_eq!(drive.state(), PowerState::OperationEnabled);
    }
}
