//! The hardware-driver stub behind the backend trait: [`HwBackend`] is an
//! [`ArmDriver`] over a [`Fieldbus`] (the [`SimulatedBus`] by default).
//!
//! This adapter implements today's `inchworm_sim::Backend` (wire setpoints
//! in, lifecycle checks here) and is the one file to port when the
//! redrawn boundary (typed commands, a non-fatal fault path) lands: the
//! driver underneath already takes typed references and reports its fault
//! in [`crate::arm_driver::DriverReading`]. Today's trait has no fault in
//! its measured state, so faults are visible only through [`HwBackend::fault`].
//!
//! - `configure`: the driver opens its bus for the setup, writes each
//!   drive's setup, reads and calibrates the encoders;
//! - `activate`: the enable sequence;
//! - `write`: the setpoint is checked ([`validate_setpoint`]); an applied
//!   one becomes target counts and coil outputs, a refused one holds;
//! - `read`: measured joints, coil currents and sensor-confirmed latches;
//! - `deactivate`: disable operation, targets held.
use crate::arm_driver::{ArmDriver, BusOpener, DriverFault, DriverOptions};
use crate::error::DriverError;
use crate::fault_injection::Injection;
use crate::fieldbus::Fieldbus;
use crate::simulated_bus::SimulatedBus;
use inchworm_kinematics::{ArmEnd, JointVector, Pose};
use inchworm_protocol::{Setpoint, SetpointVerdict};
use inchworm_sim::{
    validate_setpoint, Backend, BackendError, BackendSetup, EndState, MeasuredState,
};

/// The backend's name on the command line and in messages.
pub const HW_STUB_NAME: &str = "hw-stub";

/// The stub as a backend.
pub struct HwBackend<B: Fieldbus = SimulatedBus> {
    driver: ArmDriver<B>,
    active: bool,
    last_error: Option<DriverError>,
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
    /// The stub over any bus.
    pub fn over(options: DriverOptions, open_bus: BusOpener<B>) -> HwBackend<B> {
        HwBackend {
            driver: ArmDriver::new(options, open_bus),
            active: false,
            last_error: None,
        }
    }

    /// The driver, for status and in-process fault injection.
    pub fn driver(&self) -> &ArmDriver<B> {
        &self.driver
    }

    /// The driver, mutable.
    pub fn driver_mut(&mut self) -> &mut ArmDriver<B> {
        &mut self.driver
    }

    /// The standing fault.
    pub fn fault(&self) -> Option<&DriverFault> {
        self.driver.fault()
    }

    /// The driver error behind the last refused `configure` or `activate`
    /// (today's trait has no variant to carry it).
    pub fn last_error(&self) -> Option<&DriverError> {
        self.last_error.as_ref()
    }

    fn advance(&mut self, now_ns: u64) -> Result<(), BackendError> {
        self.driver
            .advance(now_ns)
            .map_err(|t| BackendError::TimeWentBackwards {
                previous_ns: t.previous_ns,
                now_ns: t.now_ns,
            })
    }
}

/// The checks of a setup every backend makes (the same as the kinematic
/// backend's; the redrawn boundary has one `BackendSetup::check` for all).
fn check_setup(setup: &BackendSetup) -> Result<(), BackendError> {
    let BackendSetup {
        arm,
        world,
        initial,
    } = setup;
    if world.bases.is_empty() {
        return Err(BackendError::WorldWithoutBases {
            world: world.name.clone(),
        });
    }
    if initial.support_base >= world.bases.len() {
        return Err(BackendError::UnknownBase {
            index: initial.support_base,
            count: world.bases.len(),
            world: world.name.clone(),
        });
    }
    if !initial.support_roll.is_finite() {
        return Err(BackendError::InitialRollNotFinite {
            roll: initial.support_roll,
        });
    }
    for (joint, (value, limits)) in initial.q.iter().zip(arm.limits.iter()).enumerate() {
        if !(value.is_finite() && *value >= limits.min && *value <= limits.max) {
            return Err(BackendError::InitialJointOutsideLimits {
                joint,
                value: *value,
                min: limits.min,
                max: limits.max,
            });
        }
    }
    Ok(())
}

impl<B: Fieldbus> Backend for HwBackend<B> {
    fn name(&self) -> &'static str {
        HW_STUB_NAME
    }

    fn configure(&mut self, setup: BackendSetup) -> Result<(), BackendError> {
        if self.active {
            return Err(BackendError::ConfigureWhileActive);
        }
        check_setup(&setup)?;
        self.driver.configure(&setup).map_err(|e| {
            self.last_error = Some(e);
            BackendError::ActivateBeforeConfigure
        })
    }

    fn activate(&mut self, now_ns: u64) -> Result<(), BackendError> {
        if self.active {
            return Err(BackendError::AlreadyActive);
        }
        if !self.driver.is_configured() {
            return Err(BackendError::ActivateBeforeConfigure);
        }
        self.advance(now_ns)?;
        self.driver.activate(now_ns).map_err(|e| {
            self.last_error = Some(e);
            BackendError::NotActive {
                operation: "activate (the enable sequence failed)",
            }
        })?;
        self.active = true;
        Ok(())
    }

    fn read(&mut self, now_ns: u64) -> Result<MeasuredState, BackendError> {
        if !self.driver.is_configured() {
            return Err(BackendError::NotConfigured { operation: "read" });
        }
        self.advance(now_ns)?;
        let reading = self
            .driver
            .reading()
            .ok_or(BackendError::NotConfigured { operation: "read" })?;
        let end = |e: usize| EndState {
            magnet_on: reading.ends[e].magnet_on,
            latched_base: reading.ends[e].latched_base,
            latch_failed: reading.ends[e].latch_failed,
        };
        Ok(MeasuredState {
            time_ns: now_ns,
            q: reading.q,
            qd: reading.qd,
            ends: [end(0), end(1)],
            free_floating: reading.free_floating,
        })
    }

    fn write(&mut self, setpoint: &Setpoint, now_ns: u64) -> Result<SetpointVerdict, BackendError> {
        let Some(limits) = self.driver.limits().copied() else {
            return Err(BackendError::NotConfigured { operation: "write" });
        };
        if !self.active {
            return Err(BackendError::NotActive { operation: "write" });
        }
        self.advance(now_ns)?;
        let verdict = validate_setpoint(setpoint, &limits);
        if verdict == SetpointVerdict::Applied {
            let q = JointVector::from(setpoint.q);
            self.driver
                .apply(&q, [setpoint.magnet(0), setpoint.magnet(1)], now_ns);
        } else {
            self.driver.hold();
        }
        Ok(verdict)
    }

    fn deactivate(&mut self) -> Result<(), BackendError> {
        if !self.active {
            return Err(BackendError::NotActive {
                operation: "deactivate",
            });
        }
        self.driver.deactivate();
        self.active = false;
        Ok(())
    }

    fn end_pose_in_world(&self, end: ArmEnd) -> Result<Pose, BackendError> {
        self.driver
            .end_pose(end)
            .ok_or(BackendError::NotConfigured {
                operation: "end_pose_in_world",
            })
    }
}
