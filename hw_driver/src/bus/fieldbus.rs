//! The seam to real hardware: what the driver needs from a cyclic fieldbus.
//! [`crate::SimulatedBus`] implements it in memory; an EtherCAT master
//! (ethercrab) would implement it over a network interface.
use crate::bus::cycle_time::CycleTime;
use crate::bus::object_dictionary::DriveSetup;
use crate::bus::process_image::ProcessImage;
use crate::error::BusError;

/// The working counter a cycle's frame came back with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkingCounter(pub u16);

/// A cyclic fieldbus with seven CiA 402 drives and two magnet controllers.
///
/// Contract:
/// - [`Fieldbus::exchange`] is one bus cycle: the image's outputs go to the
///   devices and, if the frame comes back whole, the devices' inputs are
///   written into the image. It returns the working counter; anything but
///   [`Fieldbus::expected_working_counter`] means the inputs in the image are
///   stale (the frame was lost or a device did not answer) and the cycle
///   counts as lost.
/// - The caller paces the cycles at [`Fieldbus::cycle_time`]; the
///   simulated bus advances its devices one cycle per call.
/// - [`Fieldbus::write_drive_setup`] is acyclic (mailbox, SDO), before the
///   drives are enabled.
pub trait Fieldbus {
    /// A short name for messages.
    fn name(&self) -> &'static str;
    /// The bus cycle.
    fn cycle_time(&self) -> CycleTime;
    /// The working counter of a cycle every device answered.
    fn expected_working_counter(&self) -> WorkingCounter;
    /// Write `setup` to the drive of `joint` (model numbering).
    fn write_drive_setup(&mut self, joint: usize, setup: &DriveSetup) -> Result<(), BusError>;
    /// One cycle; see the trait docs.
    fn exchange(&mut self, image: &mut ProcessImage) -> WorkingCounter;
}
