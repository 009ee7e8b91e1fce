//! Faults the simulated bus can be told to produce, for tests and
//! demonstrations: from the command line (`armhw --inject SPEC`, repeatable)
//! or in-process ([`crate::SimulatedBus::inject`]).
//!
//! Specs (joints numbered 1 to 7 as people number them, ends 0 and 1; times
//! in seconds from the bus's start):
//! - `drive-fault:joint=J,at=SECONDS`: the drive faults (error code 0xFF01);
//!   a fault reset clears it;
//! - `frame-loss:rate=R`: each frame is lost with probability R (0 to 1);
//! - `encoder-stuck:joint=J,at=SECONDS`: the encoder reads the same count from
//!   then on; the drive's position loop pushes on until the following error
//!   faults it;
//! - `latch-sensor-dead:end=E`: the latch sensor of end E reads false;
//! - `weak-magnet:end=E`: the magnet of end E holds [`WEAK_MAGNET_SHARE`] of its
//!   force (worn pole faces), its current normal: the hold test's pull tears it;
//! - `weak-coil:end=E`: the coil of end E settles at [`WEAK_COIL_SHARE`] of its
//!   nominal current, below the holding current: it grips, but the hold test's
//!   current check fails it;
//! - `drive-stuck:joint=J`: the drive never finishes its self-test, so
//!   enabling times out naming it;
//! - `estop:at=SECONDS[,for=SECONDS]`: the emergency-stop button is pressed at
//!   `at` (and let go `for` seconds later; held for good without `for`).
use crate::error::InjectSpecError;
use inchworm_kinematics::{ArmEnd, JOINTS};
use std::str::FromStr;
use std::time::Duration;

pub use inchworm_kinematics::WEAK_MAGNET_SHARE;
/// The share of its nominal current a `weak-coil` gives: 600 of 1500 mA, below the
/// 750 mA holding current (and above the grip current).
pub const WEAK_COIL_SHARE: f64 = 0.4;

/// One fault to inject.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Injection {
    /// The drive of `joint` (model numbering, 0 = joint 1) faults at `at`.
    DriveFault {
        /// Joint index (0 = joint 1).
        joint: usize,
        /// Bus time of the fault.
        at: Duration,
    },
    /// Each frame is lost with probability `rate`.
    FrameLoss {
        /// 0 to 1.
        rate: f64,
    },
    /// The encoder of `joint` sticks at `at`.
    EncoderStuck {
        /// Joint index (0 = joint 1).
        joint: usize,
        /// Bus time it sticks.
        at: Duration,
    },
    /// The latch sensor of `end` reads false.
    LatchSensorDead {
        /// The end.
        end: ArmEnd,
    },
    /// The magnet of `end` holds [`WEAK_MAGNET_SHARE`] of its force.
    WeakMagnet {
        /// The end.
        end: ArmEnd,
    },
    /// The coil of `end` gives [`WEAK_COIL_SHARE`] of its nominal current.
    WeakCoil {
        /// The end.
        end: ArmEnd,
    },
    /// The drive of `joint` never becomes ready.
    DriveStuck {
        /// Joint index (0 = joint 1).
        joint: usize,
    },
    /// The emergency-stop button is pressed at `at`, and let go after `held` if given.
    EmergencyStop {
        /// Bus time it is pressed.
        at: Duration,
        /// How long it stays pressed (`None`: for good).
        held: Option<Duration>,
    },
}

struct Params<'a> {
    spec: &'a str,
    pairs: Vec<(&'a str, &'a str)>,
}

impl<'a> Params<'a> {
    fn parse(
        spec: &'a str,
        text: &'a str,
        allowed: &[&str],
    ) -> Result<Params<'a>, InjectSpecError> {
        let mut pairs = Vec::new();
        for pair in text.split(',').filter(|p| !p.is_empty()) {
            let Some((key, value)) = pair.split_once('=') else {
                return Err(bad(spec, format!("`{pair}` is not KEY=VALUE")));
            };
            if !allowed.contains(&key) {
                return Err(bad(
                    spec,
                    format!(
                        "unknown key `{key}`; this kind takes {}",
                        allowed.join(", ")
                    ),
                ));
            }
            pairs.push((key, value));
        }
        Ok(Params { spec, pairs })
    }

    fn get(&self, key: &str) -> Result<&'a str, InjectSpecError> {
        self.pairs
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| *v)
            .ok_or_else(|| bad(self.spec, format!("missing `{key}=`")))
    }

    fn joint(&self) -> Result<usize, InjectSpecError> {
        let value = self.get("joint")?;
        match value.parse::<usize>() {
            Ok(j) if (1..=JOINTS).contains(&j) => Ok(j - 1),
            _ => Err(bad(
                self.spec,
                format!("joint={value}: joints are 1 to {JOINTS}"),
            )),
        }
    }

    fn at(&self) -> Result<Duration, InjectSpecError> {
        self.seconds("at")
    }

    fn seconds(&self, key: &str) -> Result<Duration, InjectSpecError> {
        let value = self.get(key)?;
        match value.parse::<f64>() {
            Ok(s) if s.is_finite() && s >= 0.0 => Ok(Duration::from_secs_f64(s)),
            _ => Err(bad(self.spec, format!("{key}={value}: seconds, 0 or more"))),
        }
    }

    fn end(&self) -> Result<ArmEnd, InjectSpecError> {
        match self.get("end")? {
            "0" => Ok(ArmEnd::End0),
            "1" => Ok(ArmEnd::End1),
            value => Err(bad(self.spec, format!("end={value}: ends are 0 and 1"))),
        }
    }

    fn has(&self, key: &str) -> bool {
        self.pairs.iter().any(|(k, _)| *k == key)
    }
}

fn bad(spec: &str, problem: String) -> InjectSpecError {
    InjectSpecError::BadParameter {
        spec: spec.to_string(),
        problem,
    }
}

impl FromStr for Injection {
    type Err = InjectSpecError;

    fn from_str(spec: &str) -> Result<Injection, InjectSpecError> {
        let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
        match kind {
            "drive-fault" => {
                let p = Params::parse(spec, rest, &["joint", "at"])?;
                Ok(Injection::DriveFault {
                    joint: p.joint()?,
                    at: p.at()?,
                })
            }
            "encoder-stuck" => {
                let p = Params::parse(spec, rest, &["joint", "at"])?;
                Ok(Injection::EncoderStuck {
                    joint: p.joint()?,
                    at: p.at()?,
                })
            }
            "frame-loss" => {
                let p = Params::parse(spec, rest, &["rate"])?;
                let value = p.get("rate")?;
                match value.parse::<f64>() {
                    Ok(rate) if (0.0..=1.0).contains(&rate) => Ok(Injection::FrameLoss { rate }),
                    _ => Err(bad(spec, format!("rate={value}: a probability, 0 to 1"))),
                }
            }
            "latch-sensor-dead" => Ok(Injection::LatchSensorDead {
                end: Params::parse(spec, rest, &["end"])?.end()?,
            }),
            "weak-magnet" => Ok(Injection::WeakMagnet {
                end: Params::parse(spec, rest, &["end"])?.end()?,
            }),
            "weak-coil" => Ok(Injection::WeakCoil {
                end: Params::parse(spec, rest, &["end"])?.end()?,
            }),
            "drive-stuck" => {
                let p = Params::parse(spec, rest, &["joint"])?;
                Ok(Injection::DriveStuck { joint: p.joint()? })
            }
            "estop" => {
                let p = Params::parse(spec, rest, &["at", "for"])?;
                Ok(Injection::EmergencyStop {
                    at: p.at()?,
                    held: if p.has("for") {
                        Some(p.seconds("for")?)
                    } else {
                        None
                    },
                })
            }
            _ => Err(InjectSpecError::UnknownKind {
                spec: spec.to_string(),
                kind: kind.to_string(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_parses() {
        assert_eq!(
            "drive-fault:joint=3,at=1.5".parse(),
            Ok(Injection::DriveFault {
                joint: 2,
                at: Duration::from_millis(1_500)
            })
        );
        assert_eq!(
            "frame-loss:rate=0.25".parse(),
            Ok(Injection::FrameLoss { rate: 0.25 })
        );
        assert_eq!(
            "encoder-stuck:at=0,joint=7".parse(),
            Ok(Injection::EncoderStuck {
                joint: 6,
                at: Duration::ZERO
            })
        );
        assert_eq!(
            "latch-sensor-dead:end=1".parse(),
            Ok(Injection::LatchSensorDead { end: ArmEnd::End1 })
        );
        assert_eq!(
            "weak-magnet:end=0".parse(),
            Ok(Injection::WeakMagnet { end: ArmEnd::End0 })
        );
        assert_eq!(
            "weak-coil:end=1".parse(),
            Ok(Injection::WeakCoil { end: ArmEnd::End1 })
        );
        assert_eq!(
            "drive-stuck:joint=1".parse(),
            Ok(Injection::DriveStuck { joint: 0 })
        );
        assert_eq!(
            "estop:at=2.5".parse(),
            Ok(Injection::EmergencyStop {
                at: Duration::from_millis(2_500),
                held: None
            })
        );
        assert_eq!(
            "estop:at=1,for=0.5".parse(),
            Ok(Injection::EmergencyStop {
                at: Duration::from_secs(1),
                held: Some(Duration::from_millis(500))
            })
        );
    }

    #[test]
    fn bad_specs_name_the_key_and_value() {
        for (spec, needle) in [
            ("drive-fault:joint=8,at=1", "joint=8"),
            ("drive-fault:joint=0,at=1", "joint=0"),
            ("drive-fault:joint=2", "missing `at=`"),
            ("frame-loss:rate=1.5", "rate=1.5"),
            ("frame-loss:rate=0.1,joint=2", "unknown key `joint`"),
            ("latch-sensor-dead:end=2", "end=2"),
            ("weak-magnet:end=3", "end=3"),
            ("weak-coil:joint=1", "unknown key `joint`"),
            ("encoder-stuck:joint=2,at=-1", "at=-1"),
            ("encoder-stuck:joint", "not KEY=VALUE"),
            ("estop:at=1,for=-2", "for=-2"),
            ("estop:for=2", "missing `at=`"),
        ] {
            let error = spec.parse::<Injection>().expect_err(spec).to_string();
            assert!(error.contains(needle), "`{spec}` gave `{error}`");
            assert!(error.contains(spec), "`{error}` names the spec");
        }
        assert!(matches!(
            "brownout:at=1".parse::<Injection>(),
            Err(InjectSpecError::UnknownKind { .. })
        ));
    }
}
