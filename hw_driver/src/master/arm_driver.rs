//! The master side: what a real driver for the arm does over any
//! [`Fieldbus`], cycle by cycle.
//!
//! Lifecycle, as a real driver runs it:
//! - **configure**: open the bus for the setup, write each drive's setup
//!   ([`DriveSetup`]: mode 8, following window and timeout, interpolation
//!   period = the bus cycle), run one cycle with the power stages off to
//!   read the absolute encoders, and calibrate each joint so that what it
//!   reads is the setup's initial angle;
//! - **activate**: the enable sequence over as many cycles as it takes
//!   ([`enable_step`]: fault reset on a rising edge, shutdown, switch on,
//!   enable operation), every target written as the actual position so that
//!   enabling never jumps; after [`DriverOptions::enable_timeout`] it fails
//!   naming the first drive not enabled and its state;
//! - **cyclic**: an applied setpoint's joints become target counts; each
//!   cycle the target moves towards them by at most the joint's velocity
//!   limit (in whole counts), so the drives never see a jump; statuswords and
//!   actual positions become the measured state; [`ArmDriver::hold`], or no
//!   new reference for [`DriverOptions::hold_timeout`], holds the arm where
//!   it is;
//! - **deactivate**: disable operation (switched on), targets held;
//! - **emergency stop** ([`ArmDriver::emergency_stop`], the setpoints' brake
//!   command, or the estop input of the process image): quick stop for
//!   [`DriverOptions::quick_stop_time`], then the brake outputs on for
//!   [`DriverOptions::brake_engage_time`], then the drives disabled (switch on
//!   disabled) with the brakes holding; setpoints are ignored. It is latched:
//!   only a reset request ([`ArmDriver::arm_estop_release`]) with the input let
//!   go, followed by a brake release ([`ArmDriver::release_brakes`]), enables
//!   the drives again where the arm is, then lifts the brakes;
//! - **faults**: a drive leaving operation enabled, [`FrameLossMonitor`]'s
//!   limit of frames lost in a row, or a latch sensor dropping while its
//!   coil is on and no other end is latched, puts every drive into quick stop and records a
//!   [`DriverFault`]; setpoints are then ignored (the coils keep their last
//!   command: a fault never drops the arm) until [`ArmDriver::reset`] runs
//!   the enable sequence again where the arm is.
//!
//! Magnets: the coil output follows the setpoint; a latch is confirmed only
//! by the debounced sensor, and the base it is on is the one whose capture
//! envelope holds the end's measured pose (nearest base if none does). A
//! coil on for [`DriverOptions::latch_timeout`] without a confirmation is a
//! failed attempt. A magnet is reported on when its coil current is up.
//!
//! Cycles run on the caller's clock: every call advances the bus through the
//! cycle instants that have passed. The enable sequence (activate, reset)
//! runs its cycles back to back at the instant it is called: on the
//! simulated bus they take no time of the caller's (a real master would
//! block for them, and its caller's clock would move on).
use crate::bus::cia402_state::{enable_step, Command, PowerState};
use crate::bus::cycle_time::CycleTime;
use crate::bus::encoder::{EncoderScale, JointEncoder};
use crate::bus::fieldbus::Fieldbus;
use crate::bus::object_dictionary::{DriveSetup, MODE_CYCLIC_SYNCHRONOUS_POSITION};
use crate::bus::process_image::{ProcessImage, ENDS};
use crate::error::{BusError, DriverError};
use crate::master::frame_loss::{FrameLossMonitor, FrameVerdict, FRAME_LOSS_LIMIT};
use crate::master::latch_debounce::Debounced;
use crate::master::latched_poses::LatchedPoses;
use inchworm_backend::{BackendSetup, DriveReading};
use inchworm_kinematics::{capture_offset, capturing_base};
use inchworm_kinematics::{ArmEnd, JointLimits, JointVector, Pose, World, JOINTS};
use inchworm_protocol::FaultCode;
use std::time::Duration;

const BOTH_ENDS: [ArmEnd; 2] = [ArmEnd::End0, ArmEnd::End1];

/// Tuning of the driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverOptions {
    /// The bus cycle.
    pub cycle: CycleTime,
    /// Without a new reference for this long, the arm holds (`None`: the
    /// caller runs the watchdog).
    pub hold_timeout: Option<Duration>,
    /// The enable sequence gives up after this long.
    pub enable_timeout: Duration,
    /// 0x6065, in radians of joint motion.
    pub following_window_rad: f64,
    /// 0x6066.
    pub following_timeout_ms: u16,
    /// The latch sensor must read the same this long to count.
    pub latch_debounce: Duration,
    /// A coil on this long without a confirmed latch is a failed attempt.
    pub latch_timeout: Duration,
    /// Frames lost in a row that make a bus fault.
    pub frame_loss_limit: u32,
    /// Coil current from which a magnet is reported on (mA).
    pub coil_on_ma: u16,
    /// An emergency stop holds the drives in quick stop this long before the brakes.
    pub quick_stop_time: Duration,
    /// The brake outputs are on this long before the drives are disabled.
    pub brake_engage_time: Duration,
}

impl Default for DriverOptions {
    fn default() -> DriverOptions {
        DriverOptions {
            cycle: CycleTime::DEFAULT,
            hold_timeout: Some(Duration::from_millis(50)),
            enable_timeout: Duration::from_millis(250),
            following_window_rad: 0.05,
            following_timeout_ms: 20,
            latch_debounce: Duration::from_millis(3),
            latch_timeout: Duration::from_millis(100),
            frame_loss_limit: FRAME_LOSS_LIMIT,
            coil_on_ma: 750,
            quick_stop_time: Duration::from_millis(10),
            brake_engage_time: Duration::from_millis(20),
        }
    }
}

/// A fault the driver holds the arm for until reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverFault {
    /// A drive left operation enabled.
    Drive {
        /// Joint (model numbering, 0 = joint 1).
        joint: usize,
        /// The state it reported.
        state: PowerState,
        /// Its error code (0x603F).
        error_code: u16,
    },
    /// Too many frames lost in a row.
    BusLost {
        /// Lost in a row when the fault was declared.
        consecutive: u32,
    },
    /// A latch sensor went off with its coil on.
    LatchDropped {
        /// The end.
        end: ArmEnd,
    },
}

impl DriverFault {
    /// The wire code of this fault.
    pub fn code(&self) -> FaultCode {
        match self {
            DriverFault::Drive { .. } => FaultCode::DriveFault,
            DriverFault::BusLost { .. } => FaultCode::BusLost,
            DriverFault::LatchDropped { .. } => FaultCode::LatchDropped,
        }
    }
}

impl std::fmt::Display for DriverFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DriverFault::Drive {
                joint,
                state,
                error_code,
            } => write!(
                f,
                "drive of joint {} is in `{state}`, error code 0x{error_code:04X}",
                joint + 1
            ),
            DriverFault::BusLost { consecutive } => {
                write!(f, "{consecutive} bus frames lost in a row")
            }
            DriverFault::LatchDropped { end } => write!(
                f,
                "latch sensor of end {} went off with its coil on",
                end.index()
            ),
        }
    }
}

/// One drive as the driver last saw it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveStatus {
    /// The CiA 402 state from the statusword.
    pub state: PowerState,
    /// 0x603F.
    pub error_code: u16,
    /// 0x6064 (counts).
    pub position_counts: i32,
}

/// One magnet controller as the driver last saw it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MagnetStatus {
    /// The coil output as commanded.
    pub coil: bool,
    /// The latch sensor, debounced.
    pub sensor: bool,
    /// The coil current (mA).
    pub current_ma: u16,
}

/// One arm end as the driver measured it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EndReading {
    /// The coil current is up (at least [`DriverOptions::coil_on_ma`]).
    pub magnet_on: bool,
    /// The coil current (mA).
    pub coil_current_ma: u16,
    /// The base the debounced sensor confirms this end latched to.
    pub latched_base: Option<usize>,
    /// The coil was on for the latch timeout without a confirmation.
    pub latch_failed: bool,
}

/// What the driver measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverReading {
    /// Joint positions (rad).
    pub q: JointVector,
    /// Joint velocities (rad/s).
    pub qd: JointVector,
    /// Per end.
    pub ends: [EndReading; ENDS],
    /// Neither end's sensor confirms a latch.
    pub free_floating: bool,
    /// The standing fault.
    pub fault: Option<DriverFault>,
    /// The brake outputs are on.
    pub brakes_engaged: bool,
    /// The emergency-stop input is pressed.
    pub estop_input: bool,
    /// Where an emergency stop stands (`None`: none).
    pub estop: Option<EstopStage>,
}

/// The stages of the driver's emergency stop, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstopStage {
    /// Every drive in quick stop.
    QuickStop,
    /// Brake outputs on, drives still in quick stop.
    Braking,
    /// Drives disabled, brakes holding.
    Disabled,
}

/// What the driver is doing with the drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Power stages off (disable voltage), before the first activation.
    PowerOff,
    /// The enable sequence is running.
    Enabling,
    /// Operation enabled, following the targets.
    Operating,
    /// Deactivated: disable operation, targets held.
    Disabled,
    /// Faulted: quick stop.
    QuickStopped,
    /// Emergency stop, at `stage` since `since_ns`.
    EmergencyStop { stage: EstopStage, since_ns: u64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct EndTracker {
    sensor: Debounced,
    latched_base: Option<usize>,
    coil_on_since_ns: Option<u64>,
    latch_failed: bool,
    current_ma: u16,
}

#[derive(Debug, Clone)]
struct Arm {
    world: World,
    encoders: [JointEncoder; JOINTS],
    limits: [JointLimits; JOINTS],
    max_step_counts: [i64; JOINTS],
    desired: [i32; JOINTS],
    coil: [bool; ENDS],
    ends: [EndTracker; ENDS],
    poses: LatchedPoses,
    q: JointVector,
    qd: JointVector,
    hold_deadline_ns: Option<u64>,
}

/// Opens the bus for a setup (the simulated bus builds its arm there; a real
/// master would ignore the setup and open its network interface).
pub type BusOpener<B> = Box<dyn FnMut(&BackendSetup, CycleTime) -> Result<B, BusError> + Send>;

/// The driver of seven drives and two magnet controllers over a bus, once
/// configured ([`ArmDriver::configure`] opens the bus and returns it): there
/// is no driver without its bus and its calibrated arm.
pub struct ArmDriver<B: Fieldbus> {
    options: DriverOptions,
    bus: B,
    image: ProcessImage,
    arm: Arm,
    mode: Mode,
    active: bool,
    fault: Option<DriverFault>,
    frame_loss: FrameLossMonitor,
    next_cycle_ns: Option<u64>,
    last_now_ns: Option<u64>,
    /// The estop input as last read.
    estop_input: bool,
    /// A reset arrived with the estop input let go: the next brake release may run.
    estop_release_armed: bool,
}

/// The caller's time went backwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeWentBackwards {
    /// The latest time seen.
    pub previous_ns: u64,
    /// The earlier time handed in.
    pub now_ns: u64,
}

impl<B: Fieldbus> ArmDriver<B> {
    /// The latest time handed in (ns, the caller's clock).
    pub fn now_ns(&self) -> Option<u64> {
        self.last_now_ns
    }

    /// The options.
    pub fn options(&self) -> &DriverOptions {
        &self.options
    }

    /// Active (activated and not deactivated; a fault does not deactivate).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The fault the arm is held for, if any.
    pub fn fault(&self) -> Option<&DriverFault> {
        self.fault.as_ref()
    }

    /// The bus, for in-process fault injection and inspection.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// Lost-frame counters.
    pub fn frame_loss(&self) -> &FrameLossMonitor {
        &self.frame_loss
    }

    /// Each drive as last seen.
    pub fn drive_status(&self) -> [DriveStatus; JOINTS] {
        std::array::from_fn(|joint| {
            let inputs = &self.image.drive_inputs[joint];
            DriveStatus {
                state: PowerState::from_statusword(inputs.statusword),
                error_code: inputs.error_code,
                position_counts: inputs.position_actual,
            }
        })
    }

    /// Each drive for the boundary: state, error code and following error
    /// (the target last sent minus the actual position, in radians).
    pub fn drive_readings(&self) -> [DriveReading; JOINTS] {
        let arm = &self.arm;
        std::array::from_fn(|joint| {
            let inputs = &self.image.drive_inputs[joint];
            let encoder = &arm.encoders[joint];
            let target = self.image.drive_outputs[joint].target_position;
            DriveReading {
                state: PowerState::from_statusword(inputs.statusword).into(),
                error_code: inputs.error_code,
                following_error_rad: encoder.to_rad(target)
                    - encoder.to_rad(inputs.position_actual),
            }
        })
    }

    /// Each magnet controller as last seen.
    pub fn magnet_status(&self) -> [MagnetStatus; ENDS] {
        std::array::from_fn(|end| MagnetStatus {
            coil: self.image.magnet_outputs[end].coil,
            sensor: self.arm.ends[end].sensor.level(),
            current_ma: self.image.magnet_inputs[end].coil_current_ma,
        })
    }

    /// Open the bus for `setup` with `open_bus`, write every drive's setup,
    /// read the encoders and calibrate: the driver, configured, its power
    /// stages off.
    pub fn configure(
        options: DriverOptions,
        open_bus: &mut BusOpener<B>,
        setup: &BackendSetup,
    ) -> Result<ArmDriver<B>, DriverError> {
        let cycle = options.cycle;
        let mut bus = open_bus(setup, cycle).map_err(|source| DriverError::Setup { source })?;
        let scale = EncoderScale::STUB;
        let window = (options.following_window_rad / scale.rad_per_count()).round() as u32;
        let drive_setup = DriveSetup {
            mode: MODE_CYCLIC_SYNCHRONOUS_POSITION,
            following_window_counts: window,
            following_timeout_ms: options.following_timeout_ms,
            interpolation_period_us: cycle.micros(),
        };
        for joint in 0..JOINTS {
            bus.write_drive_setup(joint, &drive_setup)
                .map_err(|source| DriverError::Setup { source })?;
        }
        let mut image = ProcessImage::default();
        for joint in 0..JOINTS {
            image.drive_outputs[joint].controlword = Command::DisableVoltage.controlword();
            image.drive_outputs[joint].mode = MODE_CYCLIC_SYNCHRONOUS_POSITION;
        }
        let support = setup.initial.support;
        image.magnet_outputs[support.index()].coil = true;
        // The first read of the drives' positions, retried over the enable sequence's
        // time: one lost frame is not a silent bus.
        let attempts = cycle.cycles_in(options.enable_timeout).max(1);
        let read =
            (0..attempts).any(|_| bus.exchange(&mut image) == bus.expected_working_counter());
        if !read {
            return Err(DriverError::BusSilent { cycles: attempts });
        }
        let encoders: [JointEncoder; JOINTS] = std::array::from_fn(|joint| {
            JointEncoder::calibrated(
                scale,
                image.drive_inputs[joint].position_actual,
                setup.initial.q[joint],
            )
        });
        let debounce = cycle.cycles_in(options.latch_debounce);
        let ends = std::array::from_fn(|end| {
            let is_support = end == support.index();
            EndTracker {
                sensor: Debounced::new(is_support, debounce),
                latched_base: is_support.then_some(setup.initial.support_base),
                coil_on_since_ns: None,
                latch_failed: false,
                current_ma: image.magnet_inputs[end].coil_current_ma,
            }
        });
        let support_pose = setup
            .world
            .bases
            .get(setup.initial.support_base)
            .map(|base| base.frame(setup.initial.support_roll) * support.latch_offset())
            .unwrap_or_else(Pose::identity);
        let mut coil = [false; ENDS];
        coil[support.index()] = true;
        let arm = &setup.arm;
        let arm = Arm {
            world: setup.world.clone(),
            encoders,
            limits: arm.limits,
            max_step_counts: std::array::from_fn(|joint| {
                let per_s = scale.counts_per_s_floor(arm.limits[joint].max_velocity);
                (per_s as f64 * cycle.seconds()).floor() as i64
            }),
            desired: std::array::from_fn(|joint| image.drive_inputs[joint].position_actual),
            coil,
            ends,
            poses: LatchedPoses::new(arm, support, support_pose),
            q: std::array::from_fn::<f64, JOINTS, _>(|joint| {
                encoders[joint].to_rad(image.drive_inputs[joint].position_actual)
            })
            .into(),
            qd: JointVector::zeros(),
            hold_deadline_ns: None,
        };
        Ok(ArmDriver {
            options,
            bus,
            image,
            arm,
            mode: Mode::PowerOff,
            active: false,
            fault: None,
            frame_loss: FrameLossMonitor::with_limit(options.frame_loss_limit),
            next_cycle_ns: None,
            last_now_ns: None,
            estop_input: false,
            estop_release_armed: false,
        })
    }

    /// Start an emergency stop at the time last advanced to (nothing if one runs):
    /// quick stop, then brakes, then drives disabled (see the module's text).
    pub fn emergency_stop(&mut self) {
        if matches!(self.mode, Mode::EmergencyStop { .. }) {
            return;
        }
        self.hold();
        self.estop_release_armed = false;
        self.mode = Mode::EmergencyStop {
            stage: EstopStage::QuickStop,
            since_ns: self.last_now_ns.unwrap_or(0),
        };
    }

    /// Where the emergency stop stands, if one does.
    pub fn estop_stage(&self) -> Option<EstopStage> {
        match self.mode {
            Mode::EmergencyStop { stage, .. } => Some(stage),
            _ => None,
        }
    }

    /// The user's reset during an emergency stop: arms the brake release if the
    /// estop input is let go and the stop has reached its last stage. `true` when armed.
    pub fn arm_estop_release(&mut self) -> bool {
        let done = self.estop_stage() == Some(EstopStage::Disabled);
        self.estop_release_armed = done && !self.estop_input;
        self.estop_release_armed
    }

    /// Lift an emergency stop once a reset armed it: the enable sequence where the
    /// arm is, then the brakes off (the arm holds until a new setpoint). Nothing
    /// when no release is armed. A drive that does not enable is the fault.
    pub fn release_brakes(&mut self, now_ns: u64) -> Result<bool, DriverError> {
        if !self.estop_release_armed || self.estop_input {
            return Ok(false);
        }
        self.estop_release_armed = false;
        self.advance(now_ns).ok();
        match self.enable_sequence() {
            Ok(()) => {
                // Enabled: the brakes come off with the next frame.
                for outputs in &mut self.image.drive_outputs {
                    outputs.brake = false;
                }
                Ok(true)
            }
            Err(e) => {
                if let DriverError::EnableTimeout {
                    joint,
                    state,
                    error_code,
                    ..
                } = e
                {
                    self.declare(DriverFault::Drive {
                        joint,
                        state,
                        error_code,
                    });
                }
                Err(e)
            }
        }
    }

    /// Advance the bus to `now_ns`, then run the enable sequence.
    pub fn activate(&mut self, now_ns: u64) -> Result<(), DriverError> {
        self.advance(now_ns).ok();
        self.fault = None;
        self.enable_sequence()?;
        self.active = true;
        Ok(())
    }

    /// Clear a fault: the enable sequence again (fault reset on the rising
    /// edge of controlword bit 7, shutdown, switch on, enable operation),
    /// where the arm is. The arm holds until a new setpoint arrives. A drive
    /// that does not follow is an error, and the driver stays faulted (quick
    /// stop) with that drive as its fault.
    pub fn reset(&mut self, now_ns: u64) -> Result<(), DriverError> {
        self.advance(now_ns).ok();
        self.fault = None;
        self.frame_loss.clear_run();
        let result = self.enable_sequence();
        if let Err(e) = &result {
            let fault = match *e {
                DriverError::EnableTimeout {
                    joint,
                    state,
                    error_code,
                    ..
                } => DriverFault::Drive {
                    joint,
                    state,
                    error_code,
                },
                _ => DriverFault::BusLost {
                    consecutive: self.frame_loss.consecutive(),
                },
            };
            self.declare(fault);
        }
        result
    }

    /// Disable operation; targets held.
    pub fn deactivate(&mut self) {
        self.hold();
        self.mode = Mode::Disabled;
        self.active = false;
    }

    /// Run the bus up to `now_ns`.
    pub fn advance(&mut self, now_ns: u64) -> Result<(), TimeWentBackwards> {
        if let Some(previous_ns) = self.last_now_ns {
            if now_ns < previous_ns {
                return Err(TimeWentBackwards {
                    previous_ns,
                    now_ns,
                });
            }
        }
        self.last_now_ns = Some(now_ns);
        let cycle_ns = self.options.cycle.nanos();
        let mut next = self
            .next_cycle_ns
            .unwrap_or(now_ns.saturating_add(cycle_ns));
        while next <= now_ns {
            self.cycle_at(next);
            next += cycle_ns;
        }
        self.next_cycle_ns = Some(next);
        Ok(())
    }

    /// Take a new reference at `now_ns` (already advanced to): joint
    /// positions (checked by the caller: finite, inside the limits) and the
    /// magnet commands. Ignored while faulted: the arm holds until reset.
    pub fn apply(&mut self, q: &JointVector, magnets: [bool; ENDS], now_ns: u64) {
        let hold_timeout_ns = self.options.hold_timeout.map(|t| t.as_nanos() as u64);
        if self.fault.is_some() {
            return;
        }
        let arm = &mut self.arm;
        if matches!(self.mode, Mode::EmergencyStop { .. }) {
            // The joints stand; the coils still follow (the daemon keeps a holding
            // magnet on and switches a free end's off).
            for (end, on) in magnets.into_iter().enumerate() {
                if !on {
                    arm.ends[end].coil_on_since_ns = None;
                }
                arm.coil[end] = on;
            }
            return;
        }
        for joint in 0..JOINTS {
            arm.desired[joint] = arm.encoders[joint].to_counts(q[joint]);
        }
        for (end, on) in magnets.into_iter().enumerate() {
            if on && !arm.coil[end] {
                arm.ends[end].coil_on_since_ns = Some(now_ns);
                arm.ends[end].latch_failed = false;
            }
            if !on {
                arm.ends[end].coil_on_since_ns = None;
            }
            arm.coil[end] = on;
        }
        arm.hold_deadline_ns = hold_timeout_ns.map(|timeout| now_ns.saturating_add(timeout));
    }

    /// The joint limits of the configured arm.
    pub fn limits(&self) -> &[JointLimits; JOINTS] {
        &self.arm.limits
    }

    /// What the driver measured, as of the last whole frame.
    pub fn reading(&self) -> DriverReading {
        let arm = &self.arm;
        let end = |e: usize| {
            let tracker = &arm.ends[e];
            EndReading {
                magnet_on: tracker.current_ma >= self.options.coil_on_ma,
                coil_current_ma: tracker.current_ma,
                latched_base: tracker.latched_base,
                latch_failed: tracker.latch_failed,
            }
        };
        DriverReading {
            q: arm.q,
            qd: arm.qd,
            ends: [end(0), end(1)],
            free_floating: arm.poses.free_floating(),
            fault: self.fault,
            brakes_engaged: self.image.drive_outputs.iter().all(|d| d.brake),
            estop_input: self.estop_input,
            estop: self.estop_stage(),
        }
    }

    /// World pose of `end` as the driver estimates it.
    pub fn end_pose(&self, end: ArmEnd) -> Pose {
        self.arm.poses.end_pose(end, &self.arm.q)
    }

    /// Hold where the drives are: desired := actual. Magnet commands stay.
    pub fn hold(&mut self) {
        for joint in 0..JOINTS {
            let actual = self.image.drive_inputs[joint].position_actual;
            self.arm.desired[joint] = actual;
            self.image.drive_outputs[joint].target_position = actual;
        }
        self.arm.hold_deadline_ns = None;
    }

    fn enable_sequence(&mut self) -> Result<(), DriverError> {
        let cycles = self.options.cycle.cycles_in(self.options.enable_timeout);
        let t = self.last_now_ns.unwrap_or(0);
        self.mode = Mode::Enabling;
        let mut answered = false;
        for _ in 0..cycles {
            let whole = self.cycle_at(t);
            answered |= whole;
            let enabled = self
                .drive_status()
                .iter()
                .all(|d| d.state == PowerState::OperationEnabled);
            if whole && enabled {
                self.hold();
                self.mode = Mode::Operating;
                return Ok(());
            }
        }
        self.mode = Mode::QuickStopped;
        if !answered {
            return Err(DriverError::BusSilent { cycles });
        }
        let status = self.drive_status();
        let (joint, drive) = status
            .iter()
            .enumerate()
            .find(|(_, d)| d.state != PowerState::OperationEnabled)
            .map(|(joint, d)| (joint, *d))
            .unwrap_or((0, status[0]));
        Err(DriverError::EnableTimeout {
            joint,
            state: drive.state,
            error_code: drive.error_code,
            cycles,
        })
    }

    /// An emergency stop's next stage once its time is up.
    fn advance_estop(&mut self, t_ns: u64) {
        let Mode::EmergencyStop { stage, since_ns } = self.mode else {
            return;
        };
        let elapsed = t_ns.saturating_sub(since_ns);
        let next = match stage {
            EstopStage::QuickStop if elapsed >= self.options.quick_stop_time.as_nanos() as u64 => {
                EstopStage::Braking
            }
            EstopStage::Braking if elapsed >= self.options.brake_engage_time.as_nanos() as u64 => {
                EstopStage::Disabled
            }
            _ => return,
        };
        self.mode = Mode::EmergencyStop {
            stage: next,
            since_ns: t_ns,
        };
    }

    /// One bus cycle at `t_ns`; true when the frame came back whole.
    fn cycle_at(&mut self, t_ns: u64) -> bool {
        self.advance_estop(t_ns);
        if self.mode == Mode::Operating {
            let due = self
                .arm
                .hold_deadline_ns
                .is_some_and(|deadline| t_ns >= deadline);
            if due {
                self.hold();
            }
        }
        self.fill_outputs();
        let bus = &mut self.bus;
        let whole = bus.exchange(&mut self.image) == bus.expected_working_counter();
        match self.frame_loss.record(whole) {
            FrameVerdict::Fault { consecutive } if self.mode == Mode::Operating => {
                self.declare(DriverFault::BusLost { consecutive });
            }
            _ => {}
        }
        if whole {
            self.take_inputs(t_ns);
        }
        whole
    }

    fn fill_outputs(&mut self) {
        let arm = &self.arm;
        for joint in 0..JOINTS {
            let inputs = self.image.drive_inputs[joint];
            let outputs = &mut self.image.drive_outputs[joint];
            let actual = inputs.position_actual;
            outputs.mode = MODE_CYCLIC_SYNCHRONOUS_POSITION;
            // The brakes hold through an emergency stop's last two stages and come
            // off only once the drives are enabled again (operating).
            outputs.brake = match self.mode {
                Mode::EmergencyStop { stage, .. } => stage != EstopStage::QuickStop,
                Mode::Operating => false,
                _ => outputs.brake,
            };
            let (controlword, target) = match self.mode {
                Mode::PowerOff => (Command::DisableVoltage.controlword(), actual),
                Mode::Enabling => (
                    enable_step(
                        PowerState::from_statusword(inputs.statusword),
                        outputs.controlword,
                    ),
                    actual,
                ),
                Mode::Operating => {
                    let previous = i64::from(outputs.target_position);
                    let step = (i64::from(arm.desired[joint]) - previous)
                        .clamp(-arm.max_step_counts[joint], arm.max_step_counts[joint]);
                    (
                        Command::EnableOperation.controlword(),
                        (previous + step) as i32,
                    )
                }
                Mode::Disabled => (Command::SwitchOn.controlword(), outputs.target_position),
                Mode::QuickStopped => (Command::QuickStop.controlword(), actual),
                Mode::EmergencyStop { stage, .. } => match stage {
                    EstopStage::QuickStop | EstopStage::Braking => {
                        (Command::QuickStop.controlword(), actual)
                    }
                    EstopStage::Disabled => (Command::DisableVoltage.controlword(), actual),
                },
            };
            outputs.controlword = controlword;
            outputs.target_position = target;
        }
        for end in 0..ENDS {
            self.image.magnet_outputs[end].coil = arm.coil[end];
        }
    }

    fn take_inputs(&mut self, t_ns: u64) {
        let latch_timeout_ns = self.options.latch_timeout.as_nanos() as u64;
        let mut new_fault = None;
        let arm = &mut self.arm;
        for joint in 0..JOINTS {
            let inputs = self.image.drive_inputs[joint];
            arm.q[joint] = arm.encoders[joint].to_rad(inputs.position_actual);
            arm.qd[joint] = arm.encoders[joint].velocity_to_rad_per_s(inputs.velocity_actual);
            let state = PowerState::from_statusword(inputs.statusword);
            if self.mode == Mode::Operating
                && new_fault.is_none()
                && state != PowerState::OperationEnabled
            {
                new_fault = Some(DriverFault::Drive {
                    joint,
                    state,
                    error_code: inputs.error_code,
                });
            }
        }
        self.estop_input = self.image.safety_inputs.estop_pressed;
        for end in BOTH_ENDS {
            let e = end.index();
            let inputs = self.image.magnet_inputs[e];
            let was = arm.ends[e].sensor.level();
            let now = arm.ends[e].sensor.update(inputs.latch_sensor);
            arm.ends[e].current_ma = inputs.coil_current_ma;
            if now && !was {
                let occupied = arm.ends[end.other().index()].latched_base;
                let pose = arm.poses.end_pose(end, &arm.q);
                let base = capturing_base(&arm.world, end, &pose, occupied)
                    .or_else(|| nearest_base(&arm.world, end, &pose, occupied));
                arm.ends[e].latched_base = base;
                arm.ends[e].latch_failed = false;
                arm.ends[e].coil_on_since_ns = None;
                arm.poses.latch(end, &arm.q);
            } else if was && !now {
                arm.ends[e].latched_base = None;
                arm.poses.release(end);
                // A latch lost with the other end still latched (a second latch torn
                // by the daemon's hold test) leaves the arm held: the daemon decides.
                let held = arm.ends[end.other().index()].latched_base.is_some();
                if arm.coil[e] && !held && new_fault.is_none() && self.mode == Mode::Operating {
                    new_fault = Some(DriverFault::LatchDropped { end });
                }
            }
            let attempt_expired = arm.ends[e]
                .coil_on_since_ns
                .is_some_and(|since| t_ns.saturating_sub(since) >= latch_timeout_ns);
            if attempt_expired && !now {
                arm.ends[e].latch_failed = true;
            }
        }
        if let Some(fault) = new_fault {
            self.declare(fault);
        }
        if self.estop_input {
            self.emergency_stop();
        }
    }

    /// Record `fault` (the first one stays), quick-stop every drive, hold.
    fn declare(&mut self, fault: DriverFault) {
        if self.fault.is_none() {
            self.fault = Some(fault);
        }
        self.hold();
        self.mode = Mode::QuickStopped;
    }
}

fn nearest_base(world: &World, end: ArmEnd, pose: &Pose, occupied: Option<usize>) -> Option<usize> {
    world
        .bases
        .iter()
        .enumerate()
        .filter(|(index, _)| Some(*index) != occupied)
        .map(|(index, base)| (index, capture_offset(end, pose, base).distance))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(index, _)| index)
}
