//! The bus cycle: a power of two times 125 µs, as drives in cyclic
//! synchronous position mode require. One place checks it.
use crate::error::CycleTimeError;
use std::time::Duration;

/// The base period of CSP drives (µs).
pub const BASE_CYCLE_US: u32 = 125;
/// The largest power of two accepted: 125 µs × 2^6 = 8 ms.
pub const MAX_CYCLE_EXPONENT: u32 = 6;

/// A valid bus cycle time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleTime {
    micros: u32,
}

impl CycleTime {
    /// 1 ms, the default (1 kHz, the daemon's rate).
    pub const DEFAULT: CycleTime = CycleTime { micros: 1_000 };

    /// `micros` if it is 125 µs × 2^k with k in 0..=6; otherwise the error
    /// names the value and the accepted ones.
    pub fn from_micros(micros: u32) -> Result<CycleTime, CycleTimeError> {
        let valid = micros.is_multiple_of(BASE_CYCLE_US)
            && (micros / BASE_CYCLE_US).is_power_of_two()
            && (micros / BASE_CYCLE_US).trailing_zeros() <= MAX_CYCLE_EXPONENT;
        if valid {
            Ok(CycleTime { micros })
        } else {
            Err(CycleTimeError::NotPowerOfTwo { micros })
        }
    }

    /// The cycle (µs).
    pub fn micros(self) -> u32 {
        self.micros
    }

    /// The cycle (ns).
    pub fn nanos(self) -> u64 {
        u64::from(self.micros) * 1_000
    }

    /// The cycle (s).
    pub fn seconds(self) -> f64 {
        f64::from(self.micros) * 1e-6
    }

    /// The cycle as a duration.
    pub fn duration(self) -> Duration {
        Duration::from_micros(u64::from(self.micros))
    }

    /// Whole cycles in `duration`, rounded up (at least one).
    pub fn cycles_in(self, duration: Duration) -> u32 {
        let cycles = duration.as_nanos().div_ceil(u128::from(self.nanos()));
        cycles.clamp(1, u128::from(u32::MAX)) as u32
    }
}

impl std::str::FromStr for CycleTime {
    type Err = CycleTimeError;

    /// Microseconds, as `--cycle-us` takes them.
    fn from_str(text: &str) -> Result<CycleTime, CycleTimeError> {
        let micros = text
            .parse::<u32>()
            .map_err(|_| CycleTimeError::NotANumber {
                text: text.to_string(),
            })?;
        CycleTime::from_micros(micros)
    }
}

/// The accepted cycle times (µs), for messages.
pub fn accepted_micros() -> impl Iterator<Item = u32> {
    (0..=MAX_CYCLE_EXPONENT).map(|k| BASE_CYCLE_US << k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powers_of_two_times_125_us_are_accepted() {
        for micros in [125, 250, 500, 1_000, 2_000, 4_000, 8_000] {
            assert_eq!(
                CycleTime::from_micros(micros).map(|c| c.micros()),
                Ok(micros)
            );
        }
        assert_eq!(
            accepted_micros().collect::<Vec<_>>(),
            [125, 250, 500, 1_000, 2_000, 4_000, 8_000]
        );
    }

    #[test]
    fn other_cycle_times_are_refused_with_the_value() {
        for micros in [0, 100, 375, 750, 1_500, 3_000, 16_000, 1_024] {
            let error = CycleTime::from_micros(micros).expect_err("refused");
            assert_eq!(error, CycleTimeError::NotPowerOfTwo { micros });
            assert!(error.to_string().contains(&micros.to_string()));
        }
    }

    #[test]
    fn the_command_line_form_is_microseconds() {
        assert_eq!("500".parse::<CycleTime>().map(|c| c.micros()), Ok(500));
        assert_eq!(
            "1ms".parse::<CycleTime>(),
            Err(CycleTimeError::NotANumber {
                text: "1ms".to_string()
            })
        );
        assert_eq!(
            "1500".parse::<CycleTime>(),
            Err(CycleTimeError::NotPowerOfTwo { micros: 1500 })
        );
    }
}
