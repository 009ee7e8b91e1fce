//! `armsim --inject SPEC`: faults a simulator is started with. Only the physics
//! backend models a magnet's holding force, so only it takes `weak-magnet`.
use crate::PhysicsOptions;
use std::str::FromStr;
use thiserror::Error;

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimInjection {
    /// `weak-magnet:end=E`: end E's magnet holds [`PhysicsOptions::WEAK_MAGNET_SHARE`]
    /// of the holding force and torque.
    WeakMagnet { end: usize },
}

/// Why an `--inject` spec was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SimInjectionError {
    #[error("`{0}` is not a fault armsim injects (known: weak-magnet:end=E)")]
    Unknown(String),
    #[error("weak-magnet: `{0}` is not `end=0` or `end=1`")]
    BadEnd(String),
    #[error("--inject {spec}: only the physics backend models a magnet's holding force; this is `{backend}`")]
    NotModelled { spec: String, backend: String },
}

impl FromStr for SimInjection {
    type Err = SimInjectionError;

    fn from_str(spec: &str) -> Result<SimInjection, SimInjectionError> {
        let (kind, args) = spec.split_once(':').unwrap_or((spec, ""));
        match kind {
            "weak-magnet" => match args {
                "end=0" => Ok(SimInjection::WeakMagnet { end: 0 }),
                "end=1" => Ok(SimInjection::WeakMagnet { end: 1 }),
                other => Err(SimInjectionError::BadEnd(other.to_string())),
            },
            _ => Err(SimInjectionError::Unknown(spec.to_string())),
        }
    }
}

impl SimInjection {
    /// The physics options with this fault in them.
    pub fn apply(self, options: &mut PhysicsOptions) {
        match self {
            SimInjection::WeakMagnet { end } => {
                options.holding_share[end] = PhysicsOptions::WEAK_MAGNET_SHARE;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weak_magnet_specs_parse_and_weaken_only_their_end() {
        let injection: SimInjection = "weak-magnet:end=1".parse().unwrap();
        let mut options = PhysicsOptions::default();
        injection.apply(&mut options);
        assert_eq!(
            options.holding_share,
            [1.0, PhysicsOptions::WEAK_MAGNET_SHARE]
        );
        assert_eq!(
            "weak-magnet:end=2".parse::<SimInjection>(),
            Err(SimInjectionError::BadEnd("end=2".into()))
        );
        assert!(matches!(
            "strong-magnet".parse::<SimInjection>(),
            Err(SimInjectionError::Unknown(_))
        ));
    }
}
