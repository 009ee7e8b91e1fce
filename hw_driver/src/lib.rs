//! armhw: the hardware-driver stub. Seven CiA 402 servo drives in cyclic
//! synchronous position mode and two electromagnet controllers on a cyclic
//! fieldbus, behind the same backend boundary as the simulators, so that
//! replacing [`SimulatedBus`] with a real EtherCAT master is the only step
//! left to drive the real arm.
//!
//! - The device side, simulated: [`cia402_state`] (the power state machine
//!   and statusword), [`object_dictionary`], [`servo_drive`] (a drive with a
//!   lagging motor, following-error window and timeout), [`encoder`] (counts
//!   and gear ratio), [`magnet_controller`] (coil, sensor, current),
//!   [`arm_plant`] (the physical arm and its latches).
//! - The bus: [`process_image`], the [`Fieldbus`] trait, [`SimulatedBus`],
//!   [`cycle_time`] (powers of two times 125 µs), [`frame_loss`].
//! - The master side, ours whatever the bus: [`arm_driver`] (configure,
//!   enable sequence, cyclic exchange, faults, reset), [`latch_debounce`],
//!   [`latched_poses`].
//! - [`fault_injection`]: the `--inject` knobs.
//! - [`hw_backend`]: the driver behind the boundary's `Backend` trait.

pub mod arm_driver;
pub mod arm_plant;
pub mod cia402_state;
pub mod cycle_time;
pub mod encoder;
pub mod error;
#[cfg(feature = "ethercrab")]
pub mod ethercrab_bus;
pub mod fault_injection;
pub mod fieldbus;
pub mod frame_loss;
pub mod hw_backend;
pub mod latch_debounce;
pub mod latched_poses;
pub mod magnet_controller;
pub mod object_dictionary;
pub mod process_image;
pub mod registry;
pub mod servo_drive;
pub mod simulated_bus;

pub use arm_driver::{
    ArmDriver, DriveStatus, DriverFault, DriverOptions, EstopStage, MagnetStatus,
};
pub use cia402_state::{Command, PowerState};
pub use cycle_time::CycleTime;
pub use error::{BusError, CycleTimeError, DriverError, InjectSpecError};
pub use fault_injection::Injection;
pub use fieldbus::{Fieldbus, WorkingCounter};
pub use frame_loss::{FrameLossMonitor, FRAME_LOSS_LIMIT};
pub use hw_backend::{HwBackend, HW_STUB_NAME};
pub use registry::HW_BACKENDS;

#[cfg(feature = "ethercrab")]
pub use ethercrab_bus::EthercrabBus;
pub use simulated_bus::SimulatedBus;
