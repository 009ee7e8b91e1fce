//! The arm model: a standard-DH table loaded from TOML, joint limits, presets.
use crate::{error::ModelError, JOINTS};
use serde::{Deserialize, Serialize};

/// One standard-DH row: `A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` with
/// `theta = offset + sign * q_i`. Metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DhRow {
    pub a: f64,
    pub alpha: f64,
    pub d: f64,
    pub offset: f64,
    /// +1.0 or -1.0
    pub sign: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    pub min: f64,
    pub max: f64,
    pub max_velocity: f64,
    pub max_acceleration: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    pub name: String,
    pub rows: [DhRow; JOINTS],
    pub limits: [JointLimits; JOINTS],
}

impl ArmModel {
    /// A built-in preset by name: `default` or `seed`.
    pub fn preset(name: &str) -> Option<ArmModel> {
        let _ = name;
        todo!()
    }

    /// Parse a TOML text; `source_name` names the file in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<ArmModel, ModelError> {
        let _ = (text, source_name);
        todo!()
    }

    /// A preset name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<ArmModel, ModelError> {
        let _ = name_or_path;
        todo!()
    }

    /// Largest distance between the two end frames over the joint range (m).
    pub fn span(&self) -> f64 {
        crate::span::span(self)
    }
}
