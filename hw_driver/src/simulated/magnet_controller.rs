//! One simulated electromagnet controller: a digital IO device with a coil
//! output, a latch sensor input and a coil current input.
//!
//! The coil current follows the coil output with a first-order lag
//! ([`CoilModel`]). The holding force goes with the square of the current: at
//! the rated holding current it is the latch's rating
//! ([`inchworm_kinematics::LATCH_RATING`]), and below a small fraction of it the
//! magnet does not hold at all ([`MagnetController::energised`]). The latch sensor
//! reports the physical latch the simulated bus computes from the geometry and
//! this force; a dead sensor reads false whatever happens. Debouncing is the
//! master's job ([`crate::master::latch_debounce`]).
//!
//! Two wear faults: a worn magnet ([`MagnetController::weaken`]: pole faces or an
//! air gap, the force a fraction of what the current gives, the current normal) and
//! a failing coil driver ([`MagnetController::sag`]: the current settles at a
//! fraction of its nominal value, below the holding current).
use crate::bus::cycle_time::CycleTime;
use crate::bus::process_image::{MagnetInputs, MagnetOutputs};
use inchworm_kinematics::LATCH_RATING;

/// The coil's electrical behaviour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoilModel {
    /// Steady current with the coil on (mA).
    pub nominal_ma: f64,
    /// Time constant of the current (s).
    pub time_constant_s: f64,
    /// The rated holding current (mA): with it the magnet holds its rating, and the
    /// master reports the magnet on from it.
    pub holding_ma: f64,
    /// The share of the holding current below which the magnet holds nothing.
    pub grip_share: f64,
}

impl Default for CoilModel {
    fn default() -> CoilModel {
        CoilModel {
            nominal_ma: 1_500.0,
            time_constant_s: 0.002,
            holding_ma: 750.0,
            grip_share: 0.2,
        }
    }
}

/// One magnet controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnetController {
    coil: CoilModel,
    outputs: MagnetOutputs,
    current_ma: f64,
    sensor_dead: bool,
    /// The share of the force the current gives that the magnet holds (1: new).
    strength: f64,
    /// The share of the nominal current the coil driver gives (1: healthy).
    drive_share: f64,
}

impl MagnetController {
    /// A controller with the coil off, or on at its nominal current.
    pub fn new(coil: CoilModel, on: bool) -> MagnetController {
        MagnetController {
            coil,
            outputs: MagnetOutputs { coil: on },
            current_ma: if on { coil.nominal_ma } else { 0.0 },
            sensor_dead: false,
            strength: 1.0,
            drive_share: 1.0,
        }
    }

    /// Fault injection: the magnet holds `share` of the force its current gives.
    pub fn weaken(&mut self, share: f64) {
        self.strength = share.clamp(0.0, 1.0);
    }

    /// Fault injection: the coil's current settles at `share` of its nominal value.
    pub fn sag(&mut self, share: f64) {
        self.drive_share = share.clamp(0.0, 1.0);
    }

    /// The force the magnet holds now (N): the rating at the holding current, with
    /// the square of the current, none below the grip current.
    pub fn holding_force_n(&self) -> f64 {
        if !self.energised() {
            return 0.0;
        }
        let ratio = self.current_ma / self.coil.holding_ma;
        LATCH_RATING.force_n * ratio * ratio * self.strength
    }

    /// Fault injection: the latch sensor reads false from now on.
    pub fn kill_sensor(&mut self) {
        self.sensor_dead = true;
    }

    /// Current is high enough for the magnet to hold at all.
    pub fn energised(&self) -> bool {
        self.current_ma >= self.coil.holding_ma * self.coil.grip_share
    }

    /// One cycle of the coil: take the outputs if the frame arrived, let the
    /// current follow.
    pub fn drive_coil(&mut self, outputs: Option<&MagnetOutputs>, cycle: CycleTime) {
        if let Some(outputs) = outputs {
            self.outputs = *outputs;
        }
        let goal = if self.outputs.coil {
            self.coil.nominal_ma * self.drive_share
        } else {
            0.0
        };
        let gain = 1.0 - (-cycle.seconds() / self.coil.time_constant_s).exp();
        self.current_ma += (goal - self.current_ma) * gain;
    }

    /// The inputs, with the physical latch as the bus computed it.
    pub fn inputs(&self, physically_latched: bool) -> MagnetInputs {
        MagnetInputs {
            latch_sensor: physically_latched && !self.sensor_dead,
            coil_current_ma: self.current_ma.round().clamp(0.0, f64::from(u16::MAX)) as u16,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settled(mut magnet: MagnetController) -> MagnetController {
        let on = MagnetOutputs { coil: true };
        magnet.drive_coil(Some(&on), CycleTime::DEFAULT);
        for _ in 0..20 {
            magnet.drive_coil(None, CycleTime::DEFAULT);
        }
        magnet
    }

    #[test]
    fn the_current_follows_the_coil_with_a_lag() {
        let mut magnet = MagnetController::new(CoilModel::default(), false);
        let on = MagnetOutputs { coil: true };
        magnet.drive_coil(Some(&on), CycleTime::DEFAULT);
        assert!(
            magnet.inputs(false).coil_current_ma < 1_000,
            "one cycle is not enough"
        );
        let magnet = settled(magnet);
        assert!(magnet.energised());
        assert!(magnet.inputs(false).coil_current_ma > 1_400);
    }

    #[test]
    fn the_force_goes_with_the_square_of_the_current() {
        let coil = CoilModel::default();
        let healthy = settled(MagnetController::new(coil, false));
        let full = healthy.holding_force_n();
        let at_nominal = coil.nominal_ma / coil.holding_ma;
        assert!((full - LATCH_RATING.force_n * at_nominal * at_nominal).abs() < 1.0);
        assert_eq!(MagnetController::new(coil, false).holding_force_n(), 0.0);

        let mut worn = MagnetController::new(coil, false);
        worn.weaken(0.05);
        let worn = settled(worn);
        assert_eq!(
            worn.inputs(false).coil_current_ma,
            healthy.inputs(false).coil_current_ma
        );
        assert!((worn.holding_force_n() - 0.05 * full).abs() < 0.1);

        let mut sagging = MagnetController::new(coil, false);
        sagging.sag(0.4);
        let sagging = settled(sagging);
        let current = f64::from(sagging.inputs(false).coil_current_ma);
        assert!(
            current < coil.holding_ma && sagging.energised(),
            "{current} mA"
        );
        assert!(sagging.holding_force_n() < LATCH_RATING.force_n);
    }

    #[test]
    fn a_dead_sensor_reads_false_even_when_latched() {
        let mut magnet = MagnetController::new(CoilModel::default(), true);
        assert!(magnet.inputs(true).latch_sensor);
        magnet.kill_sensor();
        assert!(!magnet.inputs(true).latch_sensor);
    }
}
