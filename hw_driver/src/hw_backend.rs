//! The hardware-driver stub behind the backend boundary: [`HwBackend`] (the
//! driver's options and how to open its bus) configures into [`HwArm`], an
//! [`ArmDriver`] over a [`Fieldbus`] (the [`SimulatedBus`] by default).
//!
//! - `configure`: the driver opens its bus for the setup, writes each
//!   drive's setup, reads and calibrates the encoders ([`ArmDriver::configure`]);
//! - `activate`: the enable sequence; a drive that does not follow is an
//!   error naming it;
//! - `advance_to`: the bus cycles up to that time;
//! - `write`: joint radians become target counts, the magnet commands the
//!   coil outputs (the [`inchworm_backend::Driver`] in front has decoded and
//!   checked them, and runs the command watchdog);
//! - `read`: measured joints, coil currents and sensor-confirmed latches,
//!   and the driver's fault, if any, on the non-fatal fault path;
//! - `hold`, `deactivate`: targets := actual; disable operation;
//! - `reset_faults` (the user's `armctl reset`, through armd's setpoints):
//!   a faulted driver's fault reset and enable sequence where the arm is;
//! - `drives`: each drive's CiA 402 state, error code and following error.
use crate::bus::fieldbus::Fieldbus;
use crate::master::arm_driver::{ArmDriver, BusOpener, DriverFault, DriverOptions};
use crate::simulated::fault_injection::Injection;
use crate::simulated::simulated_bus::SimulatedBus;
use inchworm_backend::{
    Backend, BackendCommand, BackendError, BackendFault, BackendSetup, ConfiguredBackend,
    DriveReading, EndState, MeasuredState,
};
use inchworm_kinematics::{JointVector, JOINTS};
use std::sync::Arc;

/// The backend's name on the command line and in messages.
pub const HW_STUB_NAME: &str = "hw-stub";

/// The stub as a backend, before it is configured: the driver's options and
/// how to open its bus.
pub struct HwBackend<B: Fieldbus = SimulatedBus> {
    options: DriverOptions,
    open_bus: BusOpener<B>,
}

/// The stub once configured: the driver over its open bus.
pub struct HwArm<B: Fieldbus = SimulatedBus> {
    driver: ArmDriver<B>,
}

impl HwBackend<SimulatedBus> {
    /// The stub on the simulated bus with `injections`, default options.
    pub fn simulated(injections: Vec<Injection>) -> HwBackend<SimulatedBus> {
        HwBackend::with_options(DriverOptions::default(), injections)
    }

    /// The stub on the simulated bus with `options` and `injections`.
    pub fn with_options(
        options: DriverOptions,
        injections: Vec<Injection>,
    ) -> HwBackend<SimulatedBus> {
        HwBackend::over(options, SimulatedBus::opener(injections))
    }
}

impl Default for HwBackend<SimulatedBus> {
    fn default() -> HwBackend<SimulatedBus> {
        HwBackend::simulated(Vec::new())
    }
}

impl<B: Fieldbus> HwBackend<B> {
    /// The stub over any bus. The watchdog is the boundary's, so the
    /// driver's own is off.
    pub fn over(options: DriverOptions, open_bus: BusOpener<B>) -> HwBackend<B> {
        let options = DriverOptions {
            hold_timeout: None,
            ..options
        };
        HwBackend { options, open_bus }
    }
}

impl<B: Fieldbus> HwArm<B> {
    /// The driver, for status and in-process fault injection.
    pub fn driver(&self) -> &ArmDriver<B> {
        &self.driver
    }

    /// The driver, mutable.
    pub fn driver_mut(&mut self) -> &mut ArmDriver<B> {
        &mut self.driver
    }
}

fn model_error(source: crate::error::DriverError) -> BackendError {
    BackendError::Model {
        backend: HW_STUB_NAME,
        source: Arc::new(source),
    }
}

/// The wire form of a driver fault (formatted without allocating).
pub fn backend_fault(fault: &DriverFault) -> BackendFault {
    BackendFault::formatted(fault.code(), format_args!("{fault}"))
}

impl<B: Fieldbus + Send> Backend for HwBackend<B> {
    type Configured = HwArm<B>;

    fn name(&self) -> &'static str {
        HW_STUB_NAME
    }

    fn configure(mut self, setup: &BackendSetup) -> Result<HwArm<B>, BackendError> {
        let driver =
            ArmDriver::configure(self.options, &mut self.open_bus, setup).map_err(model_error)?;
        Ok(HwArm { driver })
    }
}

impl<B: Fieldbus + Send> ConfiguredBackend for HwArm<B> {
    fn name(&self) -> &'static str {
        HW_STUB_NAME
    }

    fn activate(&mut self, now_ns: u64) -> Result<(), BackendError> {
        self.driver.activate(now_ns).map_err(model_error)
    }

    fn advance_to(&mut self, now_ns: u64) {
        // The boundary's driver never hands in an earlier time.
        let _ = self.driver.advance(now_ns);
    }

    fn read(&self) -> MeasuredState {
        let reading = self.driver.reading();
        let end = |e: usize| EndState {
            magnet_on: reading.ends[e].magnet_on,
            latched_base: reading.ends[e].latched_base,
            latch_failed: reading.ends[e].latch_failed,
            coil_current_ma: reading.ends[e].coil_current_ma,
        };
        MeasuredState {
            time_ns: self.driver.now_ns().unwrap_or(0),
            q: reading.q,
            qd: reading.qd,
            effort: JointVector::zeros(),
            ends: [end(0), end(1)],
            fault: reading.fault.as_ref().map(backend_fault),
            brakes_engaged: reading.brakes_engaged,
            estop_input: reading.estop_input,
        }
    }

    /// The brake command is the daemon's emergency stop once the arm is at rest:
    /// on, the driver's stop sequence (quick stop, brakes, drives disabled); off
    /// after a reset, the enable sequence and the brakes lifted.
    fn write(&mut self, command: &BackendCommand) {
        let now_ns = self.driver.now_ns().unwrap_or(0);
        if command.brakes {
            self.driver.emergency_stop();
        } else if self.driver.estop_stage().is_some() {
            let _ = self.driver.release_brakes(now_ns);
        }
        self.driver
            .apply(&command.joints.q, command.magnets.on, now_ns);
    }

    fn hold(&mut self) {
        self.driver.hold();
    }

    fn deactivate(&mut self) {
        self.driver.deactivate();
    }

    /// The user's reset: only a faulted driver runs the fault-reset and
    /// enable sequence (a healthy one is left alone: a reset never stops a
    /// motion). A drive that does not enable stays the standing fault.
    fn reset_faults(&mut self) {
        if self.driver.estop_stage().is_some() {
            self.driver.arm_estop_release();
            return;
        }
        if self.driver.fault().is_some() {
            let now_ns = self.driver.now_ns().unwrap_or(0);
            let _ = self.driver.reset(now_ns);
        }
    }

    fn drives(&self) -> Option<[DriveReading; JOINTS]> {
        Some(self.driver.drive_readings())
    }
}
