//! One simulated electromagnet controller: a digital IO device with a coil
//! output, a latch sensor input and a coil current input.
//!
//! The coil current follows the coil output with a first-order lag
//! ([`CoilModel`]); the magnet holds only with current flowing
//! ([`MagnetController::energised`]). The latch sensor reports the physical
//! latch the simulated bus computes from the geometry; a dead sensor reads
//! false whatever happens. Debouncing is the master's job
//! ([`crate::master::latch_debounce`]).
use crate::bus::cycle_time::CycleTime;
use crate::bus::process_image::{MagnetInputs, MagnetOutputs};

/// The coil's electrical behaviour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoilModel {
    /// Steady current with the coil on (mA).
    pub nominal_ma: f64,
    /// Time constant of the current (s).
    pub time_constant_s: f64,
    /// Current from which the magnet holds, and the master reports it on (mA).
    pub holding_ma: f64,
}

impl Default for CoilModel {
    fn default() -> CoilModel {
        CoilModel {
            nominal_ma: 1_500.0,
            time_constant_s: 0.002,
            holding_ma: 750.0,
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
}

impl MagnetController {
    /// A controller with the coil off, or on at its nominal current.
    pub fn new(coil: CoilModel, on: bool) -> MagnetController {
        MagnetController {
            coil,
            outputs: MagnetOutputs { coil: on },
            current_ma: if on { coil.nominal_ma } else { 0.0 },
            sensor_dead: false,
        }
    }

    /// Fault injection: the latch sensor reads false from now on.
    pub fn kill_sensor(&mut self) {
        self.sensor_dead = true;
    }

    /// Current is high enough for the magnet to hold.
    pub fn energised(&self) -> bool {
        self.current_ma >= self.coil.holding_ma
    }

    /// One cycle of the coil: take the outputs if the frame arrived, let the
    /// current follow.
    pub fn drive_coil(&mut self, outputs: Option<&MagnetOutputs>, cycle: CycleTime) {
        if let Some(outputs) = outputs {
            self.outputs = *outputs;
        }
        let goal = if self.outputs.coil {
            self.coil.nominal_ma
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

    #[test]
    fn the_current_follows_the_coil_with_a_lag() {
        let mut magnet = MagnetController::new(CoilModel::default(), false);
        let on = MagnetOutputs { coil: true };
        magnet.drive_coil(Some(&on), CycleTime::DEFAULT);
        assert!(!magnet.energised(), "one cycle is not enough to hold");
        for _ in 0..5 {
            magnet.drive_coil(None, CycleTime::DEFAULT);
        }
        assert!(magnet.energised());
        assert!(magnet.inputs(false).coil_current_ma > 1_000);
    }

    #[test]
    fn a_dead_sensor_reads_false_even_when_latched() {
        let mut magnet = MagnetController::new(CoilModel::default(), true);
        assert!(magnet.inputs(true).latch_sensor);
        magnet.kill_sensor();
        assert!(!magnet.inputs(true).latch_sensor);
    }
}
