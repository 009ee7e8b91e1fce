//! The arm model: a standard-DH table loaded from TOML, joint limits, presets.
//!
//! File format (SI units, one `[[joint]]` table per joint, joint 1 first):
//! ```toml
//! name = "default"          # optional, defaults to the file stem
//! [[joint]]
//! a = 0.0                   # m
//! alpha = -1.5707963267948966
//! d = 0.06                  # m
//! offset = 3.141592653589793
//! sign = 1.0                # theta = offset + sign * q
//! min = -4.71               # rad
//! max = 4.71                # rad
//! max_velocity = 1.0        # rad/s
//! max_acceleration = 2.0    # rad/s^2
//! radius = 0.02             # m, optional: the link after this joint is a capsule this thick
//! mass = 0.49               # kg, optional (see `link_mass.rs`, with `inertia` and `payload_kg`)
//! brake_torque = 20.0       # N m, optional: the torque the joint's holding brake holds against
//! ```
use crate::bounds;
use crate::link_mass::{self, LinkMass, MassEntry};
use crate::{
    error::{load_named, name_or_stem, FileError, ModelError},
    JOINTS,
};
use serde::{Deserialize, Serialize};

/// The presets' TOML, embedded: the files under `config/arms/` are the one source.
const PRESETS: [(&str, &str); 2] = [
    ("default", include_str!("../../config/arms/default.toml")),
    ("seed", include_str!("../../config/arms/seed.toml")),
];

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
    /// Capsule radius of the link each joint turns (m), for the clearance checks.
    pub link_radii: [f64; JOINTS],
    /// Mass and inertia of the link each joint turns (`link_mass.rs`).
    pub link_masses: [LinkMass; JOINTS],
    /// A point mass carried at end 1 (kg).
    pub payload_kg: f64,
    /// The torque each joint's holding brake holds against before it slips (N m).
    pub brake_torques_nm: [f64; JOINTS],
}

/// Capsule radius of a link whose `[[joint]]` gives none (m).
pub const DEFAULT_LINK_RADIUS: f64 = 0.02;

/// Holding torque of a joint brake whose `[[joint]]` gives none (N m): a small
/// space-arm joint's power-off brake (the presets' motors give at most 30 N m).
pub const DEFAULT_BRAKE_TORQUE_NM: f64 = 20.0;
/// Largest brake torque a file may give (N m): beyond any joint of an arm this size.
pub const MAX_BRAKE_TORQUE_NM: f64 = 10_000.0;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmFile {
    name: Option<String>,
    payload_kg: Option<f64>,
    joint: Vec<JointEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    a: f64,
    alpha: f64,
    d: f64,
    offset: f64,
    sign: f64,
    min: f64,
    max: f64,
    max_velocity: f64,
    max_acceleration: f64,
    radius: Option<f64>,
    mass: Option<f64>,
    inertia: Option<[f64; 3]>,
    brake_torque: Option<f64>,
}

impl ArmModel {
    /// A built-in preset by name: `default` or `seed`.
    pub fn preset(name: &str) -> Option<ArmModel> {
        let (_, text) = PRESETS.iter().find(|(preset, _)| *preset == name)?;
        Some(
            ArmModel::from_toml_str(text, &format!("preset {name}"))
                .expect("built-in arm presets are valid"),
        )
    }

    /// The names of the built-in presets.
    pub fn preset_names() -> [&'static str; 2] {
        [PRESETS[0].0, PRESETS[1].0]
    }

    /// Parse a TOML text; `source_name` names the file in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<ArmModel, ModelError> {
        let file: ArmFile = toml::from_str(text).map_err(|e| FileError::parse(source_name, &e))?;
        let invalid = |field: String, value: String, reason: &str| {
            ModelError::from(FileError::invalid(source_name, field, value, reason))
        };
        if file.joint.len() != JOINTS {
            return Err(invalid(
                "joint".to_string(),
                format!("{} rows", file.joint.len()),
                "the arm has exactly 7 joints",
            ));
        }
        for (i, j) in file.joint.iter().enumerate() {
            let fields = [
                ("a", j.a),
                ("alpha", j.alpha),
                ("d", j.d),
                ("offset", j.offset),
                ("sign", j.sign),
                ("min", j.min),
                ("max", j.max),
                ("max_velocity", j.max_velocity),
                ("max_acceleration", j.max_acceleration),
            ];
            for (name, value) in fields {
                if !value.is_finite() {
                    return Err(invalid(
                        format!("joint[{}].{name}", i + 1),
                        value.to_string(),
                        "must be a finite number",
                    ));
                }
            }
            if j.sign != 1.0 && j.sign != -1.0 {
                return Err(invalid(
                    format!("joint[{}].sign", i + 1),
                    j.sign.to_string(),
                    "must be 1.0 or -1.0",
                ));
            }
            if j.min > j.max {
                return Err(invalid(
                    format!("joint[{}].min", i + 1),
                    j.min.to_string(),
                    &format!("greater than max {}", j.max),
                ));
            }
            for (name, value) in [
                ("max_velocity", j.max_velocity),
                ("max_acceleration", j.max_acceleration),
            ] {
                if value <= 0.0 {
                    return Err(invalid(
                        format!("joint[{}].{name}", i + 1),
                        value.to_string(),
                        "must be positive",
                    ));
                }
            }
        }
        check_model_bounds(&file).map_err(|bound| FileError::out_of_bounds(source_name, bound))?;
        let link_radii = link_radii(&file.joint, source_name)?;
        let brake_torques_nm = brake_torques(&file.joint, source_name)?;
        let rows: [DhRow; JOINTS] = std::array::from_fn(|i| {
            let j = &file.joint[i];
            DhRow {
                a: j.a,
                alpha: j.alpha,
                d: j.d,
                offset: j.offset,
                sign: j.sign,
            }
        });
        let mass_entries: [MassEntry; JOINTS] = std::array::from_fn(|i| MassEntry {
            mass: file.joint[i].mass,
            inertia: file.joint[i].inertia,
        });
        let link_masses = link_mass::link_masses(&mass_entries, &rows, source_name)?;
        let payload_kg = link_mass::payload(file.payload_kg, source_name)?;
        let name = name_or_stem(file.name, source_name);
        Ok(ArmModel {
            name,
            rows,
            link_radii,
            link_masses,
            payload_kg,
            brake_torques_nm,
            limits: std::array::from_fn(|i| {
                let j = &file.joint[i];
                JointLimits {
                    min: j.min,
                    max: j.max,
                    max_velocity: j.max_velocity,
                    max_acceleration: j.max_acceleration,
                }
            }),
        })
    }

    /// A preset name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<ArmModel, ModelError> {
        load_named(
            name_or_path,
            ArmModel::preset,
            ArmModel::from_toml_str,
            |name| ModelError::UnknownArm { name },
        )
    }

    /// Largest distance between the two end frames over the joint range (m).
    pub fn span(&self) -> f64 {
        crate::span::span(self)
    }
}

/// The physical bounds of `bounds.rs`, row by row.
fn check_model_bounds(file: &ArmFile) -> Result<(), bounds::OutOfBounds> {
    for (i, j) in file.joint.iter().enumerate() {
        let field = |name: &str| format!("joint[{}].{name}", i + 1);
        bounds::check_link_length(field("a"), j.a)?;
        bounds::check_link_length(field("d"), j.d)?;
        bounds::check_joint_range(field("min"), j.min)?;
        bounds::check_joint_range(field("max"), j.max)?;
        bounds::check_joint_velocity(field("max_velocity"), j.max_velocity)?;
        bounds::check_joint_acceleration(field("max_acceleration"), j.max_acceleration)?;
    }
    Ok(())
}

/// The optional `radius` of every `[[joint]]`: positive and finite, or the default.
fn link_radii(joints: &[JointEntry], source_name: &str) -> Result<[f64; JOINTS], FileError> {
    let mut radii = [DEFAULT_LINK_RADIUS; JOINTS];
    for (i, (j, r)) in joints.iter().zip(radii.iter_mut()).enumerate() {
        if let Some(radius) = j.radius {
            if !(radius.is_finite() && radius > 0.0) {
                return Err(FileError::invalid(
                    source_name,
                    format!("joint[{}].radius", i + 1),
                    radius.to_string(),
                    "must be a positive number",
                ));
            }
            *r = radius;
        }
    }
    Ok(radii)
}

/// The optional `brake_torque` of every `[[joint]]`: positive, finite and at most
/// [`MAX_BRAKE_TORQUE_NM`], or [`DEFAULT_BRAKE_TORQUE_NM`].
fn brake_torques(joints: &[JointEntry], source_name: &str) -> Result<[f64; JOINTS], FileError> {
    let mut torques = [DEFAULT_BRAKE_TORQUE_NM; JOINTS];
    for (i, (j, t)) in joints.iter().zip(torques.iter_mut()).enumerate() {
        if let Some(torque) = j.brake_torque {
            if !(torque.is_finite() && torque > 0.0 && torque <= MAX_BRAKE_TORQUE_NM) {
                return Err(FileError::invalid(
                    source_name,
                    format!("joint[{}].brake_torque", i + 1),
                    torque.to_string(),
                    &format!("must be a torque in (0, {MAX_BRAKE_TORQUE_NM}] N m"),
                ));
            }
            *t = torque;
        }
    }
    Ok(torques)
}
