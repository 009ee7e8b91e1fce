//! The emergency stop, as the loop runs it (category 1): on `armctl estop` (or the
//! backend's own emergency-stop input) every joint decelerates at its acceleration
//! limit, whatever the phase, and once the arm is at rest the brakes engage (every
//! setpoint then carries the brake command). Meanwhile a magnet stays on exactly where
//! the backend reports its end latched: a magnet that holds the arm is never
//! de-energised, and one on a free end is switched off. The stop holds until it is
//! released (`armctl estop --release`, refused while the backend's input is pressed)
//! and then reset (`armctl reset`): the brakes come off and the arm holds from where
//! the backend measures it. Goals are refused from the stop to the reset.
//!
//! The states and their order are [`EmergencyStopState`]'s; every change is one
//! method here, called by the loop, and allocates nothing.
use crate::r#loop::abort::Abort;
use crate::r#loop::step_machine::StepMachine;
use inchworm_protocol::{EmergencyStopSource, EmergencyStopState};

/// How close the setpoint at rest must be to the measured joints before the brakes
/// engage (rad): well under one tick's motion at a joint's velocity limit.
pub const SETTLED_RAD: f64 = 1e-4;

/// The loop's emergency stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmergencyStop {
    state: EmergencyStopState,
    source: EmergencyStopSource,
}

impl Default for EmergencyStop {
    fn default() -> Self {
        EmergencyStop {
            state: EmergencyStopState::Clear,
            source: EmergencyStopSource::None,
        }
    }
}

/// Why a release or a reset of the emergency stop is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EstopRefusal {
    #[error("the arm is still stopping; release it once the brakes are on")]
    StillStopping,
    #[error("the backend's emergency-stop input is still pressed; let it go first")]
    InputPressed,
    #[error("the emergency stop is engaged: `armctl estop --release` first, then `armctl reset`")]
    NotReleased,
}

/// What the loop should do after a reset cleared the stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstopReset {
    /// No emergency stop: the reset is the fault reset it always was.
    NotEngaged,
    /// The stop is cleared: the brakes come off; hold from the measured joints.
    Cleared,
}

impl EmergencyStop {
    pub fn state(&self) -> EmergencyStopState {
        self.state
    }
    pub fn source(&self) -> EmergencyStopSource {
        self.source
    }
    /// From the stop until the reset: goals are refused.
    pub fn engaged(&self) -> bool {
        self.state != EmergencyStopState::Clear
    }
    /// The brake command of this tick's setpoint.
    pub fn brakes(&self) -> bool {
        matches!(
            self.state,
            EmergencyStopState::Braked | EmergencyStopState::Released
        )
    }

    /// The refusal a goal gets while the stop is engaged (`None` when clear).
    pub fn goal_refusal(&self) -> Option<Abort> {
        self.engaged()
            .then(|| Abort::emergency_stop_engaged(self.source.name(), self.state.name()))
    }

    /// A stop from `source`: the goal ends `aborted: emergency stop ...` and every joint
    /// decelerates at its limit. Nothing when one is engaged already (a second press
    /// while braked does not restart the deceleration).
    pub fn engage(&mut self, source: EmergencyStopSource, machine: &mut StepMachine) {
        if self.engaged() {
            if self.state == EmergencyStopState::Released {
                // Pressed again after the release: the stop holds again.
                self.state = EmergencyStopState::Braked;
                self.source = source;
            }
            return;
        }
        self.state = EmergencyStopState::Stopping;
        self.source = source;
        machine.emergency_stop(Abort::emergency_stop(source.name()));
    }

    /// Once per tick after the machine's tick: while engaged, a magnet is on exactly
    /// where the backend reports a latch; a stopping arm at rest engages the brakes.
    /// A setpoint at rest away from the measured joints `measured` (a drive that quick-
    /// stopped by itself, on its own estop input) first glides to them within the
    /// joints' limits, so that neither the brakes' release nor the reset's hold at the
    /// measured joints makes the setpoint jump.
    pub fn after_tick(
        &mut self,
        machine: &mut StepMachine,
        latched: [bool; 2],
        measured: &inchworm_kinematics::JointVector,
    ) {
        if !self.engaged() {
            return;
        }
        machine.set_magnets(latched, latched);
        let at_rest = !machine.is_busy()
            && machine.phase_code() == inchworm_protocol::PhaseCode::Idle
            && machine.setpoint().qd.iter().all(|v| *v == 0.0);
        if self.state == EmergencyStopState::Stopping && at_rest {
            let gap = (measured - machine.setpoint().q).amax();
            if gap > SETTLED_RAD {
                machine.glide_to(measured);
            } else {
                self.state = EmergencyStopState::Braked;
            }
        }
    }

    /// `armctl estop --release`: allowed once braked and the backend's input is let go.
    /// Releasing a stop that is not engaged, or released, is nothing.
    pub fn release(&mut self, input_pressed: bool) -> Result<(), EstopRefusal> {
        match self.state {
            EmergencyStopState::Clear | EmergencyStopState::Released => Ok(()),
            EmergencyStopState::Stopping => Err(EstopRefusal::StillStopping),
            EmergencyStopState::Braked if input_pressed => Err(EstopRefusal::InputPressed),
            EmergencyStopState::Braked => {
                self.state = EmergencyStopState::Released;
                Ok(())
            }
        }
    }

    /// Whether a reset may go ahead now (the command thread's answer and the loop's check).
    pub fn reset_allowed(&self) -> Result<(), EstopRefusal> {
        match self.state {
            EmergencyStopState::Clear | EmergencyStopState::Released => Ok(()),
            EmergencyStopState::Stopping | EmergencyStopState::Braked => {
                Err(EstopRefusal::NotReleased)
            }
        }
    }

    /// `armctl reset`: clears a released stop (the brakes come off).
    pub fn reset(&mut self) -> Result<EstopReset, EstopRefusal> {
        self.reset_allowed()?;
        if self.state == EmergencyStopState::Clear {
            return Ok(EstopReset::NotEngaged);
        }
        self.state = EmergencyStopState::Clear;
        Ok(EstopReset::Cleared)
    }
}

/// The command thread's copy of the loop's stop in `state` (from a snapshot), to
/// answer a release or a reset with the loop's own rule.
pub fn mirror(state: EmergencyStopState) -> EmergencyStop {
    EmergencyStop {
        state,
        ..EmergencyStop::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::{ArmModel, JointVector, World};
    use inchworm_planner::stance::Stance;
    use inchworm_planner::tuning::StepTuning;

    fn machine() -> StepMachine {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let stance = Stance::initial(&world);
        StepMachine::new(
            &model,
            &world,
            StepTuning::default(),
            0.001,
            stance,
            JointVector::from(world.home),
        )
    }

    #[test]
    fn the_stop_brakes_at_rest_and_clears_only_after_release_then_reset() {
        let mut m = machine();
        let mut e = EmergencyStop::default();
        assert!(e.goal_refusal().is_none());
        e.engage(EmergencyStopSource::Command, &mut m);
        assert_eq!(e.state(), EmergencyStopState::Stopping);
        assert!(!e.brakes());
        let refusal = e.goal_refusal().unwrap();
        assert_eq!(refusal.cause, inchworm_protocol::AbortCause::EmergencyStop);
        assert!(refusal.reason.as_str().starts_with("emergency stop"));
        assert_eq!(e.reset(), Err(EstopRefusal::NotReleased));
        assert_eq!(e.release(false), Err(EstopRefusal::StillStopping));
        let fb = crate::r#loop::step_machine::FeedbackView::at_rest([true, false], m.setpoint().q);
        for _ in 0..10 {
            m.tick(&fb);
            e.after_tick(&mut m, fb.latched, &fb.q);
        }
        assert_eq!(e.state(), EmergencyStopState::Braked);
        assert!(e.brakes());
        assert_eq!(m.magnet_on(), [true, false]);
        assert_eq!(e.release(true), Err(EstopRefusal::InputPressed));
        assert_eq!(e.reset(), Err(EstopRefusal::NotReleased));
        assert_eq!(e.release(false), Ok(()));
        assert!(e.brakes(), "released, the brakes stay on until the reset");
        assert!(e.engaged());
        assert_eq!(e.reset(), Ok(EstopReset::Cleared));
        assert!(!e.engaged() && !e.brakes());
        assert_eq!(e.reset(), Ok(EstopReset::NotEngaged));
    }

    #[test]
    fn a_magnet_is_on_exactly_where_the_backend_reports_a_latch() {
        let mut m = machine();
        let mut e = EmergencyStop::default();
        e.engage(EmergencyStopSource::BackendInput, &mut m);
        let q = m.setpoint().q;
        // Both reported latched (a stop in the release phase): both stay on.
        e.after_tick(&mut m, [true, true], &q);
        assert_eq!(m.magnet_on(), [true, true]);
        // The free end's magnet goes off.
        e.after_tick(&mut m, [true, false], &q);
        assert_eq!(m.magnet_on(), [true, false]);
    }
}
