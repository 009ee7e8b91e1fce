//! The simulated fieldbus: seven [`ServoDrive`]s and two
//! [`MagnetController`]s in memory, with the physical arm ([`ArmPlant`])
//! behind them, exchanged once per call as a real bus would once per cycle.
//!
//! Per [`Fieldbus::exchange`]:
//! 1. the bus clock advances one cycle; injections due by then take effect;
//! 2. the frame is lost with the injected probability (seeded, so runs
//!    repeat): a lost frame delivers no outputs and returns no inputs, and
//!    the working counter is 0; the devices run their cycle regardless, on
//!    the outputs they last had, as devices synchronised to distributed
//!    clocks do;
//! 3. the drives run; the plant takes the motors' positions and the coils'
//!    currents; the magnet controllers sense the latches;
//! 4. a whole frame writes the inputs into the image and returns the
//!    expected working counter (3 per device: read once, written once).
use crate::bus::cycle_time::CycleTime;
use crate::bus::encoder::{EncoderScale, JointEncoder};
use crate::bus::fieldbus::{Fieldbus, WorkingCounter};
use crate::bus::object_dictionary::{DriveSetup, ERROR_INJECTED, MODE_CYCLIC_SYNCHRONOUS_POSITION};
use crate::bus::process_image::{ProcessImage, ENDS};
use crate::error::BusError;
use crate::master::arm_driver::BusOpener;
use crate::simulated::arm_plant::ArmPlant;
use crate::simulated::fault_injection::{Injection, WEAK_COIL_SHARE, WEAK_MAGNET_SHARE};
use crate::simulated::magnet_controller::{CoilModel, MagnetController};
use crate::simulated::servo_drive::{DriveModel, ServoDrive};
use inchworm_backend::InitialState;
use inchworm_kinematics::{ArmEnd, ArmModel, JointVector, World, JOINTS};
use std::time::Duration;

/// Devices on the bus: seven drives and two magnet controllers.
pub const DEVICES: u16 = (JOINTS + ENDS) as u16;
/// Seed of the frame-loss draws.
pub const FRAME_LOSS_SEED: u64 = 0x1c0e_0002;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    injection: Injection,
    done: bool,
}

/// The simulated bus and everything on it.
#[derive(Debug, Clone)]
pub struct SimulatedBus {
    cycle: CycleTime,
    drives: [ServoDrive; JOINTS],
    motor_encoders: [JointEncoder; JOINTS],
    magnets: [MagnetController; ENDS],
    plant: ArmPlant,
    injections: Vec<Pending>,
    frame_loss_rate: f64,
    rng: fastrand::Rng,
    cycles: u64,
    frames_lost: u64,
    /// The emergency-stop button is pressed.
    estop_pressed: bool,
}

impl SimulatedBus {
    /// The bus with the arm where `initial` says, in `world`: the drives just
    /// powered on (absolute encoders reading the initial joints to the
    /// nearest count), the support end's coil on and latched.
    pub fn new(
        arm: &ArmModel,
        world: &World,
        initial: &InitialState,
        cycle: CycleTime,
    ) -> SimulatedBus {
        let scale = EncoderScale::STUB;
        let uncalibrated = JointEncoder::calibrated(scale, 0, 0.0);
        let motor_encoders: [JointEncoder; JOINTS] = std::array::from_fn(|joint| {
            let counts = uncalibrated.to_counts(initial.q[joint]);
            JointEncoder::calibrated(scale, counts, initial.q[joint])
        });
        let drives: [ServoDrive; JOINTS] = std::array::from_fn(|joint| {
            let model = DriveModel {
                max_speed_counts_per_s: scale.counts_per_s_floor(arm.limits[joint].max_velocity),
                lag_time_constant_s: DriveModel::DEFAULT_LAG_S,
                self_test_cycles: DriveModel::DEFAULT_SELF_TEST_CYCLES,
            };
            ServoDrive::powered_on(model, uncalibrated.to_counts(initial.q[joint]))
        });
        let support = initial.support;
        let support_pose = world
            .bases
            .get(initial.support_base)
            .map(|base| base.frame(initial.support_roll) * support.latch_offset())
            .unwrap_or_else(inchworm_kinematics::Pose::identity);
        let mut magnets = [MagnetController::new(CoilModel::default(), false); ENDS];
        magnets[support.index()] = MagnetController::new(CoilModel::default(), true);
        SimulatedBus {
            cycle,
            drives,
            motor_encoders,
            magnets,
            plant: ArmPlant::new(
                arm,
                world.clone(),
                initial.q,
                support,
                initial.support_base,
                support_pose,
            ),
            injections: Vec::new(),
            frame_loss_rate: 0.0,
            rng: fastrand::Rng::with_seed(FRAME_LOSS_SEED),
            cycles: 0,
            frames_lost: 0,
            estop_pressed: false,
        }
    }

    /// A [`BusOpener`] that builds a simulated bus for each setup and
    /// injects `injections` into it.
    pub fn opener(injections: Vec<Injection>) -> BusOpener<SimulatedBus> {
        Box::new(move |setup, cycle| {
            let mut bus = SimulatedBus::new(&setup.arm, &setup.world, &setup.initial, cycle);
            for injection in &injections {
                bus.inject(*injection);
            }
            Ok(bus)
        })
    }

    /// Add a fault to inject; timed ones fire once the bus time reaches them
    /// (at once if it already has), the others at once.
    pub fn inject(&mut self, injection: Injection) {
        self.injections.push(Pending {
            injection,
            done: false,
        });
        self.apply_due_injections();
    }

    /// Bus time: cycles run times the cycle.
    pub fn time(&self) -> Duration {
        Duration::from_nanos(self.cycles * self.cycle.nanos())
    }

    /// Cycles run.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Frames the bus lost (by injection).
    pub fn frames_lost(&self) -> u64 {
        self.frames_lost
    }

    /// The drive of `joint`.
    pub fn drive(&self, joint: usize) -> &ServoDrive {
        &self.drives[joint]
    }

    /// The physical arm.
    pub fn plant(&self) -> &ArmPlant {
        &self.plant
    }

    /// The true joint angles (from the motors, not the encoders).
    pub fn true_joints(&self) -> JointVector {
        JointVector::from_fn(|joint, _| {
            let counts = self.drives[joint]
                .true_position()
                .clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
            self.motor_encoders[joint].to_rad(counts)
        })
    }

    fn apply_due_injections(&mut self) {
        let now = self.time();
        for pending in self.injections.iter_mut().filter(|p| !p.done) {
            match pending.injection {
                Injection::DriveFault { joint, at } if at <= now => {
                    self.drives[joint].inject_fault(ERROR_INJECTED);
                }
                Injection::EncoderStuck { joint, at } if at <= now => {
                    self.drives[joint].stick_encoder();
                }
                Injection::FrameLoss { rate } => self.frame_loss_rate = rate,
                Injection::LatchSensorDead { end } => self.magnets[end.index()].kill_sensor(),
                Injection::WeakMagnet { end } => {
                    self.magnets[end.index()].weaken(WEAK_MAGNET_SHARE);
                }
                Injection::WeakCoil { end } => self.magnets[end.index()].sag(WEAK_COIL_SHARE),
                Injection::DriveStuck { joint } => self.drives[joint].never_become_ready(),
                Injection::EmergencyStop { at, held } if at <= now => {
                    let released = held.is_some_and(|h| at + h <= now);
                    self.estop_pressed = !released;
                    if held.is_some() && !released {
                        continue;
                    }
                }
                Injection::DriveFault { .. }
                | Injection::EncoderStuck { .. }
                | Injection::EmergencyStop { .. } => continue,
            }
            pending.done = true;
        }
    }
}

impl Fieldbus for SimulatedBus {
    fn name(&self) -> &'static str {
        "simulated"
    }

    fn cycle_time(&self) -> CycleTime {
        self.cycle
    }

    fn expected_working_counter(&self) -> WorkingCounter {
        WorkingCounter(3 * DEVICES)
    }

    fn write_drive_setup(&mut self, joint: usize, setup: &DriveSetup) -> Result<(), BusError> {
        let drive = self
            .drives
            .get_mut(joint)
            .ok_or(BusError::NoSuchDrive { joint })?;
        let [mode, _, _, period] = setup.sdo_writes();
        if setup.mode != MODE_CYCLIC_SYNCHRONOUS_POSITION {
            return Err(BusError::SdoRefused {
                joint,
                index: mode.index,
                sub_index: mode.sub_index,
                value: mode.value,
                reason: "the stub's drives run cyclic synchronous position (8) only",
            });
        }
        if setup.interpolation_period_us != self.cycle.micros() {
            return Err(BusError::SdoRefused {
                joint,
                index: period.index,
                sub_index: period.sub_index,
                value: period.value,
                reason: "the interpolation period must be the bus cycle",
            });
        }
        drive.write_setup(*setup);
        Ok(())
    }

    fn exchange(&mut self, image: &mut ProcessImage) -> WorkingCounter {
        self.cycles += 1;
        self.apply_due_injections();
        let lost = self.frame_loss_rate > 0.0 && self.rng.f64() < self.frame_loss_rate;
        let mut drive_inputs = [Default::default(); JOINTS];
        for (joint, drive) in self.drives.iter_mut().enumerate() {
            let outputs = (!lost).then_some(&image.drive_outputs[joint]);
            drive_inputs[joint] = drive.cycle(outputs, self.cycle);
        }
        let mut holding_n = [0.0; ENDS];
        for (end, magnet) in self.magnets.iter_mut().enumerate() {
            magnet.drive_coil((!lost).then_some(&image.magnet_outputs[end]), self.cycle);
            holding_n[end] = magnet.holding_force_n();
        }
        let q = self.true_joints();
        let now_ns = self.cycles * self.cycle.nanos();
        self.plant.update(now_ns, q, holding_n);
        if lost {
            self.frames_lost += 1;
            return WorkingCounter(0);
        }
        image.drive_inputs = drive_inputs;
        for end in [ArmEnd::End0, ArmEnd::End1] {
            let latched = self.plant.latched_base(end).is_some();
            image.magnet_inputs[end.index()] = self.magnets[end.index()].inputs(latched);
        }
        image.safety_inputs.estop_pressed = self.estop_pressed;
        self.expected_working_counter()
    }
}
