//! The [`Fieldbus`] over a real EtherCAT network, with the ethercrab 0.7
//! master (cargo feature `ethercrab`, not built by default). It has never run
//! here: the development machines have no EtherCAT interface. It compiles
//! against ethercrab's API and maps the same process image as the simulated
//! bus, so [`crate::ArmDriver`] runs over it unchanged.
//!
//! The network it expects, in ring order: the seven joint drives (CiA 402,
//! joint 1 first), then the two magnet IO modules (end 0, end 1).
//!
//! - [`EthercrabBus::open`]: start the frame task on `interface` (a thread
//!   of its own), discover the devices into one group (PRE-OP), map each
//!   drive's PDOs to [`process_image`](crate::bus::process_image)'s layout over
//!   the mailbox (RxPDO 0x1600: 0x6040, 0x6060, 0x607A; TxPDO 0x1A00:
//!   0x6041, 0x6061, 0x6064, 0x606C, 0x603F, assigned in 0x1C12/0x1C13), and
//!   bring the group to OP;
//! - [`Fieldbus::write_drive_setup`]: the setup's objects by SDO (0x6060,
//!   0x6065, 0x6066, 0x60C2:01/02 as value and power of ten);
//! - [`Fieldbus::exchange`]: copy the image's outputs into the group's
//!   output PDI, one `tx_rx` (logical read-write), the inputs back. An error
//!   or a timeout is working counter 0: a lost frame to the driver.
//!
//! What this does not do yet (a real deployment must): distributed clocks
//! (SYNC0 at the cycle time, `tx_rx_dc`), which CSP drives usually need;
//! pacing the cycles on a real-time thread (the caller's part, as with the
//! simulated bus); the magnet modules' own PDO layout, which depends on the
//! IO hardware chosen (here: output byte 0 bit 0 the coil; inputs byte 0
//! bit 0 the latch sensor, bytes 1..3 the coil current in mA, little
//! endian).
use crate::bus::cycle_time::CycleTime;
use crate::bus::fieldbus::{Fieldbus, WorkingCounter};
use crate::bus::object_dictionary::{
    DriveSetup, CONTROLWORD, ERROR_CODE, FOLLOWING_ERROR_TIMEOUT, FOLLOWING_ERROR_WINDOW,
    INTERPOLATION_TIME_PERIOD, MODES_OF_OPERATION, MODES_OF_OPERATION_DISPLAY, POSITION_ACTUAL,
    STATUSWORD, TARGET_POSITION, VELOCITY_ACTUAL,
};
use crate::bus::process_image::{DriveInputs, MagnetInputs, ProcessImage, ENDS};
use crate::error::BusError;
use ethercrab::subdevice_group::Op;
use ethercrab::{MainDevice, MainDeviceConfig, PduStorage, SubDeviceGroup, Timeouts};
use futures_lite::future::block_on;
use inchworm_kinematics::JOINTS;
use std::sync::Arc;

/// Devices on the network: the drives, then the magnet modules.
pub const DEVICES: usize = JOINTS + ENDS;
/// Room for devices in the group (a power of two).
const MAX_SUBDEVICES: usize = 16;
/// The process data image: 7 x (7 out + 13 in) drive bytes + 2 x (1 + 3) IO bytes.
const PDI_LEN: usize = 160;
const MAX_FRAMES: usize = 16;
const MAX_PDU_DATA: usize = PduStorage::element_size(1100);

/// One storage per process: ethercrab splits it once.
static PDU_STORAGE: PduStorage<MAX_FRAMES, MAX_PDU_DATA> = PduStorage::new();

/// RxPDO mapping (master to drive): object, sub-index 0, bit length.
const RX_PDO: [u32; 3] = [
    pdo_entry(CONTROLWORD, 16),
    pdo_entry(MODES_OF_OPERATION, 8),
    pdo_entry(TARGET_POSITION, 32),
];
/// TxPDO mapping (drive to master).
const TX_PDO: [u32; 5] = [
    pdo_entry(STATUSWORD, 16),
    pdo_entry(MODES_OF_OPERATION_DISPLAY, 8),
    pdo_entry(POSITION_ACTUAL, 32),
    pdo_entry(VELOCITY_ACTUAL, 32),
    pdo_entry(ERROR_CODE, 16),
];
const RX_PDO_MAPPING: u16 = 0x1600;
const TX_PDO_MAPPING: u16 = 0x1A00;
const RX_PDO_ASSIGN: u16 = 0x1C12;
const TX_PDO_ASSIGN: u16 = 0x1C13;

const fn pdo_entry(index: u16, bits: u8) -> u32 {
    ((index as u32) << 16) | bits as u32
}

/// The arm's EtherCAT network as a [`Fieldbus`].
pub struct EthercrabBus {
    maindevice: Arc<MainDevice<'static>>,
    group: SubDeviceGroup<MAX_SUBDEVICES, PDI_LEN, ethercrab::DefaultLock, Op>,
    cycle: CycleTime,
    expected: WorkingCounter,
}

fn master(step: &'static str) -> impl Fn(ethercrab::error::Error) -> BusError {
    move |e| BusError::Master {
        step,
        reason: e.to_string(),
    }
}

impl EthercrabBus {
    /// Bring the network on `interface` (for example `eth1`) up to OP with the
    /// arm's PDO mapping. Needs the rights to open a raw socket; once per process.
    pub fn open(interface: &str, cycle: CycleTime) -> Result<EthercrabBus, BusError> {
        let (tx, rx, pdu_loop) = PDU_STORAGE.try_split().map_err(|()| BusError::Master {
            step: "frame storage",
            reason: "already in use: one EtherCAT bus per process".to_string(),
        })?;
        let task = ethercrab::std::tx_rx_task(interface, tx, rx).map_err(|e| BusError::Master {
            step: "open interface",
            reason: format!("{interface}: {e}"),
        })?;
        std::thread::Builder::new()
            .name("ethercat-tx-rx".to_string())
            .spawn(move || block_on(task))
            .map_err(|e| BusError::Master {
                step: "frame thread",
                reason: e.to_string(),
            })?;
        let maindevice = Arc::new(MainDevice::new(
            pdu_loop,
            Timeouts::default(),
            MainDeviceConfig::default(),
        ));
        let group = block_on(
            maindevice.init_single_group::<MAX_SUBDEVICES, PDI_LEN>(ethercrab::std::ethercat_now),
        )
        .map_err(master("discover devices"))?;
        if group.len() != DEVICES {
            return Err(BusError::Devices {
                found: group.len(),
                expected: DEVICES,
            });
        }
        for joint in 0..JOINTS {
            let drive = group
                .subdevice(&maindevice, joint)
                .map_err(master("find drive"))?;
            block_on(async {
                drive.sdo_write(RX_PDO_ASSIGN, 0, 0u8).await?;
                drive.sdo_write(TX_PDO_ASSIGN, 0, 0u8).await?;
                drive.sdo_write_array(RX_PDO_MAPPING, RX_PDO).await?;
                drive.sdo_write_array(TX_PDO_MAPPING, TX_PDO).await?;
                drive
                    .sdo_write_array(RX_PDO_ASSIGN, [RX_PDO_MAPPING])
                    .await?;
                drive.sdo_write_array(TX_PDO_ASSIGN, [TX_PDO_MAPPING]).await
            })
            .map_err(master("map PDOs"))?;
        }
        let group = block_on(group.into_op(&maindevice)).map_err(master("PRE-OP to OP"))?;
        // Logical read-write: 1 per device read, 2 per device written.
        let expected = group
            .iter(&maindevice)
            .map(|d| {
                let io = d.io_raw();
                u16::from(!io.inputs().is_empty()) + 2 * u16::from(!io.outputs().is_empty())
            })
            .sum();
        Ok(EthercrabBus {
            maindevice,
            group,
            cycle,
            expected: WorkingCounter(expected),
        })
    }

    fn write_outputs(&self, image: &ProcessImage) -> Result<(), ethercrab::error::Error> {
        for (joint, out) in image.drive_outputs.iter().enumerate() {
            let drive = self.group.subdevice(&self.maindevice, joint)?;
            let mut o = drive.outputs_raw_mut();
            if o.len() >= 7 {
                o[0..2].copy_from_slice(&out.controlword.to_le_bytes());
                o[2..3].copy_from_slice(&out.mode.to_le_bytes());
                o[3..7].copy_from_slice(&out.target_position.to_le_bytes());
            }
        }
        for (end, out) in image.magnet_outputs.iter().enumerate() {
            let module = self.group.subdevice(&self.maindevice, JOINTS + end)?;
            let mut o = module.outputs_raw_mut();
            if let Some(byte) = o.first_mut() {
                *byte = u8::from(out.coil);
            }
        }
        Ok(())
    }

    fn read_inputs(&self, image: &mut ProcessImage) -> Result<(), ethercrab::error::Error> {
        for (joint, input) in image.drive_inputs.iter_mut().enumerate() {
            let drive = self.group.subdevice(&self.maindevice, joint)?;
            let i = drive.inputs_raw();
            if i.len() >= 13 {
                *input = DriveInputs {
                    statusword: u16::from_le_bytes([i[0], i[1]]),
                    mode_display: i8::from_le_bytes([i[2]]),
                    position_actual: i32::from_le_bytes([i[3], i[4], i[5], i[6]]),
                    velocity_actual: i32::from_le_bytes([i[7], i[8], i[9], i[10]]),
                    error_code: u16::from_le_bytes([i[11], i[12]]),
                };
            }
        }
        for (end, input) in image.magnet_inputs.iter_mut().enumerate() {
            let module = self.group.subdevice(&self.maindevice, JOINTS + end)?;
            let i = module.inputs_raw();
            if i.len() >= 3 {
                *input = MagnetInputs {
                    latch_sensor: i[0] & 1 != 0,
                    coil_current_ma: u16::from_le_bytes([i[1], i[2]]),
                };
                if end == 0 {
                    image.safety_inputs.estop_pressed = i[0] & 2 != 0;
                }
            }
        }
        Ok(())
    }
}

/// 0x60C2 as sub-index 1 (value, UINT8) and 2 (power of ten, INT8): the
/// cycle in the coarsest unit that holds it exactly in a byte.
pub fn interpolation_period(micros: u32) -> (u8, i8) {
    let mut value = micros;
    let mut exponent = -6i8;
    while value > u32::from(u8::MAX) && value.is_multiple_of(10) {
        value /= 10;
        exponent += 1;
    }
    (u8::try_from(value).unwrap_or(u8::MAX), exponent)
}

impl Fieldbus for EthercrabBus {
    fn name(&self) -> &'static str {
        "ethercat"
    }

    fn cycle_time(&self) -> CycleTime {
        self.cycle
    }

    fn expected_working_counter(&self) -> WorkingCounter {
        self.expected
    }

    fn write_drive_setup(&mut self, joint: usize, setup: &DriveSetup) -> Result<(), BusError> {
        if joint >= JOINTS {
            return Err(BusError::NoSuchDrive { joint });
        }
        let drive = self
            .group
            .subdevice(&self.maindevice, joint)
            .map_err(master("find drive"))?;
        let (period, exponent) = interpolation_period(setup.interpolation_period_us);
        block_on(async {
            drive.sdo_write(MODES_OF_OPERATION, 0, setup.mode).await?;
            drive
                .sdo_write(FOLLOWING_ERROR_WINDOW, 0, setup.following_window_counts)
                .await?;
            drive
                .sdo_write(FOLLOWING_ERROR_TIMEOUT, 0, setup.following_timeout_ms)
                .await?;
            drive
                .sdo_write(INTERPOLATION_TIME_PERIOD, 1, period)
                .await?;
            drive
                .sdo_write(INTERPOLATION_TIME_PERIOD, 2, exponent)
                .await
        })
        .map_err(master("write drive setup"))
    }

    fn exchange(&mut self, image: &mut ProcessImage) -> WorkingCounter {
        if self.write_outputs(image).is_err() {
            return WorkingCounter(0);
        }
        let Ok(response) = block_on(self.group.tx_rx(&self.maindevice)) else {
            return WorkingCounter(0);
        };
        let wkc = WorkingCounter(response.working_counter);
        if wkc == self.expected && self.read_inputs(image).is_err() {
            return WorkingCounter(0);
        }
        wkc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::cycle_time::accepted_micros;

    #[test]
    fn every_accepted_cycle_is_an_exact_interpolation_period() {
        for micros in accepted_micros() {
            let (value, exponent) = interpolation_period(micros);
            let seconds = f64::from(value) * 10f64.powi(i32::from(exponent));
            assert!(
                (seconds - f64::from(micros) * 1e-6).abs() < 1e-12,
                "{micros} us -> {value} x 10^{exponent}"
            );
        }
        assert_eq!(interpolation_period(1000), (100, -5));
        assert_eq!(interpolation_period(125), (125, -6));
    }

    #[test]
    fn pdo_entries_are_index_sub_index_and_bits() {
        assert_eq!(RX_PDO[0], 0x6040_0010);
        assert_eq!(TX_PDO[2], 0x6064_0020);
    }
}
