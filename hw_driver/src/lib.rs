//! armhw: the hardware-driver stub. Seven CiA 402 servo drives in cyclic
//! synchronous position mode and two electromagnet controllers on a cyclic
//! fieldbus, behind the same backend boundary as the simulators, so that
//! replacing [`SimulatedBus`] with a real EtherCAT master is the only step
//! left to drive the real arm.
//!
//! - [`bus`], what both sides share: [`bus::cia402_state`] (the power state
//!   machine and statusword), [`bus::object_dictionary`], [`bus::process_image`],
//!   the [`Fieldbus`] trait, [`bus::cycle_time`] (powers of two times 125 µs),
//!   [`bus::encoder`] (counts and gear ratio).
//! - [`simulated`], the device side: [`simulated::servo_drive`] (a drive with a
//!   lagging motor, following-error window and timeout),
//!   [`simulated::magnet_controller`] (coil, sensor, current),
//!   [`simulated::arm_plant`] (the physical arm and its latches, by the capture
//!   and electromagnet rules of `inchworm-kinematics`), [`SimulatedBus`], and
//!   [`simulated::fault_injection`] (the `--inject` knobs).
//! - [`master`], ours whatever the bus: [`master::arm_driver`] (configure,
//!   enable sequence, cyclic exchange, faults, reset), [`master::latch_debounce`],
//!   [`master::latched_poses`], [`master::frame_loss`], and the EtherCAT bus
//!   (`master::ethercrab_bus`, feature `ethercrab`).
//! - [`hw_backend`]: the driver behind the boundary's `Backend` trait.

pub mod error;
pub mod hw_backend;
pub mod registry;

/// What the master and the devices share over the bus: the process image, the CiA 402
/// objects and power states, the cycle time, the encoder conversion, the [`Fieldbus`] trait.
pub mod bus {
    pub mod cia402_state;
    pub mod cycle_time;
    pub mod encoder;
    pub mod fieldbus;
    pub mod object_dictionary;
    pub mod process_image;
}

/// The master side, kept with a real bus: the driver, latch debouncing, the pose estimate,
/// frame-loss monitoring, and the EtherCAT bus (feature `ethercrab`).
pub mod master {
    pub mod arm_driver;
    #[cfg(feature = "ethercrab")]
    pub mod ethercrab_bus;
    pub mod frame_loss;
    pub mod latch_debounce;
    pub mod latched_poses;
}

/// The simulated devices a real bus replaces: servo drives, magnet controllers, the arm
/// they move, the bus that cycles them, and the faults injected into them.
pub mod simulated {
    pub mod arm_plant;
    pub mod fault_injection;
    pub mod magnet_controller;
    pub mod servo_drive;
    pub mod simulated_bus;
}

pub use bus::cia402_state::{Command, PowerState};
pub use bus::cycle_time::CycleTime;
pub use bus::fieldbus::{Fieldbus, WorkingCounter};
pub use error::{BusError, CycleTimeError, DriverError, InjectSpecError};
pub use hw_backend::{HwArm, HwBackend, HW_STUB_NAME};
pub use master::arm_driver::{
    ArmDriver, DriveStatus, DriverFault, DriverOptions, EstopStage, MagnetStatus,
};
pub use master::frame_loss::{FrameLossMonitor, FRAME_LOSS_LIMIT};
pub use registry::HW_BACKENDS;
pub use simulated::fault_injection::Injection;

#[cfg(feature = "ethercrab")]
pub use master::ethercrab_bus::EthercrabBus;
pub use simulated::simulated_bus::SimulatedBus;
