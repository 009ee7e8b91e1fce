//! The [`Driver`]: what stands in front of every backend and enforces, once
//! for all of them, the lifecycle order, time that never decreases, the
//! wire checks ([`crate::decode_setpoint`]) and the command watchdog.
//!
//! The lifecycle is in the types, one per state, each transition consuming
//! the state before it:
//!
//! ```text
//! Driver<B> --configure--> ConfiguredDriver<C> --activate--> ActiveDriver<C>
//!                                 ^                               |
//!                                 +----------- deactivate --------+
//! ```
//!
//! ([`Driver::start`] is configure then activate.) Only an [`ActiveDriver`]
//! applies setpoints, and only a configured one can be advanced or read, so
//! a call in the wrong order does not compile:
//!
//! ```compile_fail
//! # use inchworm_backend::{ConfiguredDriver, ConfiguredBackend};
//! # use inchworm_protocol::Setpoint;
//! fn write_inactive<C: ConfiguredBackend>(driver: &mut ConfiguredDriver<C>, sp: &Setpoint) {
//!     driver.apply(sp, 0); // only an ActiveDriver applies setpoints
//! }
//! ```
//!
//! ```compile_fail
//! # use inchworm_backend::{Backend, Driver};
//! fn read_unconfigured<B: Backend>(driver: &Driver<B>) {
//!     driver.read(); // nothing to read before configure
//! }
//! ```
use crate::backend::{Backend, ConfiguredBackend};
use crate::command::decode_setpoint;
use crate::error::{BackendError, TimeWentBackwards};
use crate::fault_reset::ResetRequests;
use crate::setup::BackendSetup;
use crate::state::{DriveReading, MeasuredState};
use inchworm_kinematics::{JointLimits, JOINTS};
use inchworm_protocol::{Setpoint, SetpointVerdict};

/// Default command watchdog: 50 ms without an applied setpoint, the arm holds.
pub const DEFAULT_HOLD_TIMEOUT_NS: u64 = 50_000_000;

/// A backend not yet configured, with the checks that will stand in front
/// of it.
#[derive(Debug)]
pub struct Driver<B> {
    backend: B,
    hold_timeout_ns: u64,
    /// This backend's incarnation, which setpoints must name (0: not checked).
    incarnation: u64,
}

impl<B: Backend> Driver<B> {
    /// An unconfigured backend with the default watchdog.
    pub fn new(backend: B) -> Driver<B> {
        Driver::with_hold_timeout(backend, DEFAULT_HOLD_TIMEOUT_NS)
    }

    /// An unconfigured backend whose arm holds `hold_timeout_ns` after the
    /// last applied setpoint.
    pub fn with_hold_timeout(backend: B, hold_timeout_ns: u64) -> Driver<B> {
        Driver {
            backend,
            hold_timeout_ns,
            incarnation: 0,
        }
    }

    /// The incarnation this backend runs as: setpoints naming another are refused
    /// as stale (see [`decode_setpoint`]).
    pub fn set_incarnation(&mut self, incarnation: u64) {
        self.incarnation = incarnation;
    }

    /// The backend's name.
    pub fn name(&self) -> &'static str {
        self.backend.name()
    }

    /// Check `setup` and configure the backend with it.
    pub fn configure(
        self,
        setup: BackendSetup,
    ) -> Result<ConfiguredDriver<B::Configured>, BackendError> {
        setup.check()?;
        let backend = self.backend.configure(&setup)?;
        Ok(ConfiguredDriver {
            backend,
            hold_timeout_ns: self.hold_timeout_ns,
            incarnation: self.incarnation,
            limits: setup.arm.limits,
            now_ns: None,
            resets: ResetRequests::default(),
        })
    }

    /// Configure with `setup`, then activate at `now_ns`.
    pub fn start(
        self,
        setup: BackendSetup,
        now_ns: u64,
    ) -> Result<ActiveDriver<B::Configured>, BackendError> {
        self.configure(setup)?.activate(now_ns)
    }
}

/// A configured backend that does not follow setpoints (before `activate`,
/// after `deactivate`): it can be advanced and read.
#[derive(Debug)]
pub struct ConfiguredDriver<C> {
    backend: C,
    hold_timeout_ns: u64,
    incarnation: u64,
    /// The joint limits of the configured arm.
    limits: [JointLimits; JOINTS],
    /// The latest time handed in since `configure`.
    now_ns: Option<u64>,
    /// The user's reset requests, told from the setpoints.
    resets: ResetRequests,
}

impl<C: ConfiguredBackend> ConfiguredDriver<C> {
    /// The backend's name.
    pub fn name(&self) -> &'static str {
        self.backend.name()
    }

    /// The configured backend itself (for what only it knows).
    pub fn backend(&self) -> &C {
        &self.backend
    }

    /// The configured backend, mutably (tests reach into a model this way).
    pub fn backend_mut(&mut self) -> &mut C {
        &mut self.backend
    }

    /// Advance the model to `now_ns`.
    pub fn advance_to(&mut self, now_ns: u64) -> Result<(), TimeWentBackwards> {
        self.advance_with_watchdog(now_ns, &mut None)
    }

    /// Advance the model to `now_ns`; if `hold_deadline_ns` passes on the
    /// way, the model is advanced to that instant, told to hold (the
    /// deadline cleared), then advanced on.
    fn advance_with_watchdog(
        &mut self,
        now_ns: u64,
        hold_deadline_ns: &mut Option<u64>,
    ) -> Result<(), TimeWentBackwards> {
        if let Some(previous_ns) = self.now_ns {
            if now_ns < previous_ns {
                return Err(TimeWentBackwards {
                    previous_ns,
                    now_ns,
                });
            }
        }
        if let Some(deadline) = *hold_deadline_ns {
            if deadline <= now_ns {
                self.backend
                    .advance_to(deadline.max(self.now_ns.unwrap_or(0)));
                self.backend.hold();
                *hold_deadline_ns = None;
            }
        }
        self.backend.advance_to(now_ns);
        self.now_ns = Some(now_ns);
        Ok(())
    }

    /// The measured state at the time last advanced to.
    pub fn read(&self) -> MeasuredState {
        self.backend.read()
    }

    /// Each joint drive as last seen (`None`: the backend has no drives).
    pub fn drives(&self) -> Option<[DriveReading; JOINTS]> {
        self.backend.drives()
    }

    /// Advance to `now_ns` and start following setpoints.
    pub fn activate(mut self, now_ns: u64) -> Result<ActiveDriver<C>, BackendError> {
        self.advance_to(now_ns)?;
        self.backend.activate(now_ns)?;
        Ok(ActiveDriver {
            configured: self,
            hold_deadline_ns: None,
        })
    }
}

/// A configured backend following setpoints, behind the wire checks and
/// the command watchdog.
#[derive(Debug)]
pub struct ActiveDriver<C> {
    configured: ConfiguredDriver<C>,
    /// When the watchdog makes the arm hold, while a setpoint is followed.
    hold_deadline_ns: Option<u64>,
}

impl<C: ConfiguredBackend> ActiveDriver<C> {
    /// The backend's name.
    pub fn name(&self) -> &'static str {
        self.configured.name()
    }

    /// The configured backend itself (for what only it knows).
    pub fn backend(&self) -> &C {
        self.configured.backend()
    }

    /// The configured backend, mutably (tests reach into a model this way).
    pub fn backend_mut(&mut self) -> &mut C {
        self.configured.backend_mut()
    }

    /// Advance the model to `now_ns`. If the watchdog expires on the way,
    /// the model is advanced to that instant, told to hold, then advanced on.
    pub fn advance_to(&mut self, now_ns: u64) -> Result<(), TimeWentBackwards> {
        self.configured
            .advance_with_watchdog(now_ns, &mut self.hold_deadline_ns)
    }

    /// The measured state at the time last advanced to.
    pub fn read(&self) -> MeasuredState {
        self.configured.read()
    }

    /// Each joint drive as last seen (`None`: the backend has no drives).
    pub fn drives(&self) -> Option<[DriveReading; JOINTS]> {
        self.configured.drives()
    }

    /// Advance to `now_ns` and apply one wire setpoint: decoded and checked
    /// by [`decode_setpoint`], it becomes the backend's command; refused, the
    /// arm holds (and the refused setpoint's magnet commands are ignored).
    /// A valid setpoint that carries a new reset request
    /// ([`ResetRequests`]) first has the backend clear its fault
    /// ([`ConfiguredBackend::reset_faults`]).
    pub fn apply(
        &mut self,
        setpoint: &Setpoint,
        now_ns: u64,
    ) -> Result<SetpointVerdict, TimeWentBackwards> {
        self.advance_to(now_ns)?;
        let configured = &mut self.configured;
        match decode_setpoint(setpoint, &configured.limits, configured.incarnation) {
            Ok(command) => {
                if configured.resets.requested(setpoint) {
                    configured.backend.reset_faults();
                }
                configured.backend.write(&command);
                self.hold_deadline_ns = Some(now_ns.saturating_add(configured.hold_timeout_ns));
                Ok(SetpointVerdict::Applied)
            }
            Err(refusal) => {
                configured.backend.hold();
                self.hold_deadline_ns = None;
                Ok(refusal.verdict())
            }
        }
    }

    /// Stop following setpoints; the arm holds.
    pub fn deactivate(mut self) -> ConfiguredDriver<C> {
        self.configured.backend.deactivate();
        self.configured
    }
}
