//! The control rates armd accepts, and the warning when the machine cannot
//! hold the rate it was given. Every flag that sets a control rate (armd,
//! `armctl demo`, `armctl bench`) and the loop itself check it here.
use thiserror::Error;

/// Slowest rate: a backend holds after 50 ms without a setpoint, so the loop
/// sends at least two in that window.
pub const RATE_MIN_HZ: f64 = 40.0;
/// Fastest rate: a 50 us period is about the iceoryx2 round trip plus one IK
/// solution on these machines; beyond it every tick misses.
pub const RATE_MAX_HZ: f64 = 20_000.0;
/// Missed deadlines above this share of the deadlines are warned about.
pub const MISSED_WARNING_SHARE: f64 = 0.01;

#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("{flag} {rate_hz} Hz is outside [{RATE_MIN_HZ}, {RATE_MAX_HZ}] Hz")]
pub struct RateOutOfBounds {
    pub flag: &'static str,
    pub rate_hz: f64,
}

/// Checks a control rate given by `flag`.
pub fn check_rate(flag: &'static str, rate_hz: f64) -> Result<f64, RateOutOfBounds> {
    if (RATE_MIN_HZ..=RATE_MAX_HZ).contains(&rate_hz) {
        Ok(rate_hz)
    } else {
        Err(RateOutOfBounds { flag, rate_hz })
    }
}

/// A warning when more than [`MISSED_WARNING_SHARE`] of the deadlines were missed.
pub fn missed_rate_warning(rate_hz: f64, ticks: u64, missed: u64) -> Option<String> {
    let deadlines = ticks + missed;
    if deadlines == 0 {
        return None;
    }
    let share = missed as f64 / deadlines as f64;
    (share > MISSED_WARNING_SHARE).then(|| {
        format!(
            "warning: {:.1} % of the deadlines at {rate_hz} Hz were missed ({missed} of {deadlines}): this machine cannot hold that rate; try a lower --rate",
            share * 100.0
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_outside_the_bounds_are_refused_with_the_flag() {
        assert_eq!(check_rate("--rate", 1000.0), Ok(1000.0));
        assert_eq!(check_rate("--rate", RATE_MAX_HZ), Ok(RATE_MAX_HZ));
        for bad in [100_000.0, 0.0, -1.0, f64::NAN, f64::INFINITY, 39.0] {
            let e = check_rate("--rate", bad).unwrap_err();
            assert!(e.to_string().starts_with("--rate "), "{e}");
            assert!(e.to_string().ends_with("is outside [40, 20000] Hz"), "{e}");
        }
    }

    #[test]
    fn a_missed_share_above_one_percent_is_warned_with_the_figure() {
        assert_eq!(missed_rate_warning(1000.0, 1000, 5), None);
        let w = missed_rate_warning(100_000.0, 310, 690).unwrap();
        assert!(w.contains("69.0 % of the deadlines at 100000 Hz"), "{w}");
        assert_eq!(missed_rate_warning(1000.0, 0, 0), None);
    }
}
