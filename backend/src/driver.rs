//! The [`Driver`]: what stands in front of every backend and enforces, once
//! for all of them, the lifecycle order, time that never decreases, the
//! wire checks ([`crate::decode_setpoint`]) and the command watchdog.
use crate::backend::{Backend, SimulatorQueries};
use crate::command::decode_setpoint;
use crate::error::BackendError;
use crate::fault_reset::ResetRequests;
use crate::setup::BackendSetup;
use crate::state::{DriveReading, MeasuredState};
use inchworm_kinematics::{JointLimits, JOINTS};
use inchworm_protocol::{Setpoint, SetpointVerdict};

/// Default command watchdog: 50 ms without an applied setpoint, the arm holds.
pub const DEFAULT_HOLD_TIMEOUT_NS: u64 = 50_000_000;

/// A backend behind its lifecycle, time, wire and watchdog checks.
#[derive(Debug)]
pub struct Driver<B> {
    backend: B,
    hold_timeout_ns: u64,
    /// The joint limits of the configured arm (`None`: not configured).
    limits: Option<[JointLimits; JOINTS]>,
    active: bool,
    /// The latest time handed in since `configure`.
    now_ns: Option<u64>,
    /// When the watchdog makes the arm hold, while a setpoint is followed.
    hold_deadline_ns: Option<u64>,
    /// This backend's incarnation, which setpoints must name (0: not checked).
    incarnation: u64,
    /// The user's reset requests, told from the setpoints.
    resets: ResetRequests,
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
            limits: None,
            active: false,
            now_ns: None,
            hold_deadline_ns: None,
            incarnation: 0,
            resets: ResetRequests::default(),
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

    /// The backend itself (for what only it knows).
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The backend itself, mutably (tests reach into a model this way).
    pub fn backend_mut(&mut self) -> &mut B {
        &mut self.backend
    }

    /// Whether the backend follows setpoints.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Check `setup` and configure the backend with it. Refused while active.
    pub fn configure(&mut self, setup: BackendSetup) -> Result<(), BackendError> {
        if self.active {
            return Err(BackendError::ConfigureWhileActive);
        }
        setup.check()?;
        self.limits = None;
        self.backend.configure(&setup)?;
        self.limits = Some(setup.arm.limits);
        self.now_ns = None;
        self.hold_deadline_ns = None;
        self.resets = ResetRequests::default();
        Ok(())
    }

    /// Advance to `now_ns` and start following setpoints.
    pub fn activate(&mut self, now_ns: u64) -> Result<(), BackendError> {
        if self.active {
            return Err(BackendError::AlreadyActive);
        }
        if self.limits.is_none() {
            return Err(BackendError::ActivateBeforeConfigure);
        }
        self.advance_to(now_ns)?;
        self.backend.activate(now_ns)?;
        self.active = true;
        Ok(())
    }

    /// Advance the model to `now_ns`. If the watchdog expires on the way,
    /// the model is advanced to that instant, told to hold, then advanced on.
    pub fn advance_to(&mut self, now_ns: u64) -> Result<(), BackendError> {
        if self.limits.is_none() {
            return Err(BackendError::NotConfigured {
                operation: "advance_to",
            });
        }
        if let Some(previous_ns) = self.now_ns {
            if now_ns < previous_ns {
                return Err(BackendError::TimeWentBackwards {
                    previous_ns,
                    now_ns,
                });
            }
        }
        if let Some(deadline) = self.hold_deadline_ns {
            if deadline <= now_ns {
                self.backend
                    .advance_to(deadline.max(self.now_ns.unwrap_or(0)));
                self.backend.hold();
                self.hold_deadline_ns = None;
            }
        }
        self.backend.advance_to(now_ns);
        self.now_ns = Some(now_ns);
        Ok(())
    }

    /// The measured state at the time last advanced to.
    pub fn read(&self) -> Result<MeasuredState, BackendError> {
        if self.limits.is_none() {
            return Err(BackendError::NotConfigured { operation: "read" });
        }
        Ok(self.backend.read())
    }

    /// Advance to `now_ns` and apply one wire setpoint: decoded and checked
    /// by [`decode_setpoint`], it becomes the backend's command; refused, the
    /// arm holds (and the refused setpoint's magnet commands are ignored).
    /// A valid setpoint that carries a new reset request
    /// ([`ResetRequests`]) first has the backend clear its fault
    /// ([`Backend::reset_faults`]). `Err` is lifecycle misuse only.
    pub fn apply(
        &mut self,
        setpoint: &Setpoint,
        now_ns: u64,
    ) -> Result<SetpointVerdict, BackendError> {
        let Some(limits) = self.limits else {
            return Err(BackendError::NotConfigured { operation: "write" });
        };
        if !self.active {
            return Err(BackendError::NotActive { operation: "write" });
        }
        self.advance_to(now_ns)?;
        match decode_setpoint(setpoint, &limits, self.incarnation) {
            Ok(command) => {
                if self.resets.requested(setpoint) {
                    self.backend.reset_faults();
                }
                self.backend.write(&command);
                self.hold_deadline_ns = Some(now_ns.saturating_add(self.hold_timeout_ns));
                Ok(SetpointVerdict::Applied)
            }
            Err(refusal) => {
                self.backend.hold();
                self.hold_deadline_ns = None;
                Ok(refusal.verdict())
            }
        }
    }

    /// Each joint drive as last seen (`None`: the backend has no drives).
    pub fn drives(&self) -> Option<[DriveReading; JOINTS]> {
        self.limits.and(self.backend.drives())
    }

    /// Stop following setpoints; the arm holds.
    pub fn deactivate(&mut self) -> Result<(), BackendError> {
        if !self.active {
            return Err(BackendError::NotActive {
                operation: "deactivate",
            });
        }
        self.backend.deactivate();
        self.hold_deadline_ns = None;
        self.active = false;
        Ok(())
    }
}

impl<B: Backend + SimulatorQueries> Driver<B> {
    /// The simulator's ground truth, once configured.
    pub fn simulator(&self, operation: &'static str) -> Result<&B, BackendError> {
        if self.limits.is_none() {
            return Err(BackendError::NotConfigured { operation });
        }
        Ok(&self.backend)
    }
}
