//! The world of docking bases: geometry shared by the daemon (planning) and
//! the backends (latching). Loaded from TOML or a built-in preset.
//!
//! File format:
//! ```toml
//! name = "default"                 # optional, defaults to the file stem
//! start_roll = 0.0                 # rad, roll of end 0 on the first base
//! home = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # rad, model numbering
//! [envelope]
//! position_tolerance = 0.005       # m
//! angle_tolerance = 0.05           # rad
//! [[base]]
//! name = "floor"
//! position = [0.0, 0.0, 0.0]       # m
//! axis = [0.0, 0.0, 1.0]           # outward normal, normalised on load
//! ```
use crate::bounds;
use crate::{
    error::{load_named, name_or_stem, FileError, WorldError},
    solids::{solids_of, Solid, SolidEntry},
    Pose,
};
use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
};
use serde::Deserialize;

const PRESETS: [(&str, &str); 2] = [
    ("default", include_str!("../../config/worlds/default.toml")),
    ("module", include_str!("../../config/worlds/module.toml")),
];

/// Capture envelope of a base's electromagnet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureEnvelope {
    /// Largest distance between the end frame origin and the base point (m).
    pub position_tolerance: f64,
    /// Largest angle between the end's approach axis and the base axis (rad).
    pub angle_tolerance: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Base {
    pub name: String,
    pub position: Point3<f64>,
    /// Outward normal of the surface the base sits on.
    pub axis: Unit<Vector3<f64>>,
}

impl Base {
    /// The base frame: origin at `position`, z along `axis`, x a fixed
    /// deterministic choice perpendicular to it, rotated by `roll` about z.
    /// The fixed x is the world axis least aligned with `axis` (the first
    /// of x, y, z on a tie), made perpendicular to it.
    pub fn frame(&self, roll: f64) -> Pose {
        let z = self.axis.into_inner();
        let mut pick = 0;
        for i in 1..3 {
            if z[i].abs() < z[pick].abs() {
                pick = i;
            }
        }
        let e = Vector3::ith(pick, 1.0);
        let x = (e - z * z.dot(&e)).normalize();
        let y = z.cross(&x);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[x, y, z]),
        ));
        let roll = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        Isometry3::from_parts(Translation3::from(self.position.coords), rotation * roll)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct World {
    pub name: String,
    /// In order: the arm starts latched by end 0 on `bases[0]`.
    pub bases: Vec<Base>,
    pub envelope: CaptureEnvelope,
    /// Joint vector of the home pose (end 1 free), model numbering.
    pub home: [f64; 7],
    /// Roll of end 0 about the first base's axis at start.
    pub start_roll: f64,
    /// The plate under every base (in base order), then the declared solids.
    pub solids: Vec<Solid>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldFile {
    name: Option<String>,
    start_roll: f64,
    home: Vec<f64>,
    envelope: EnvelopeEntry,
    base: Vec<BaseEntry>,
    #[serde(default)]
    solid: Vec<SolidEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvelopeEntry {
    position_tolerance: f64,
    angle_tolerance: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BaseEntry {
    name: String,
    position: [f64; 3],
    axis: [f64; 3],
}

impl World {
    pub fn preset(name: &str) -> Option<World> {
        let (_, text) = PRESETS.iter().find(|(preset, _)| *preset == name)?;
        Some(
            World::from_toml_str(text, &format!("preset {name}"))
                .expect("built-in world presets are valid"),
        )
    }
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<World, WorldError> {
        let file: WorldFile =
            toml::from_str(text).map_err(|e| FileError::parse(source_name, &e))?;
        let invalid = |field: String, value: String, reason: &str| {
            WorldError::from(FileError::invalid(source_name, field, value, reason))
        };
        if file.home.len() != 7 {
            return Err(invalid(
                "home".into(),
                format!("{} numbers", file.home.len()),
                "needs exactly 7 joint values",
            ));
        }
        if let Some(v) = file.home.iter().find(|v| !v.is_finite()) {
            return Err(invalid("home".into(), v.to_string(), "must be finite"));
        }
        if !file.start_roll.is_finite() {
            return Err(invalid(
                "start_roll".into(),
                file.start_roll.to_string(),
                "must be finite",
            ));
        }
        for (field, value) in [
            (
                "envelope.position_tolerance",
                file.envelope.position_tolerance,
            ),
            ("envelope.angle_tolerance", file.envelope.angle_tolerance),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(
                    field.into(),
                    value.to_string(),
                    "must be a positive number",
                ));
            }
        }
        if file.base.is_empty() {
            return Err(invalid(
                "base".into(),
                "0 bases".into(),
                "needs at least one base",
            ));
        }
        let mut bases = Vec::with_capacity(file.base.len());
        for (i, b) in file.base.iter().enumerate() {
            if b.name.is_empty() || bases.iter().any(|other: &Base| other.name == b.name) {
                return Err(invalid(
                    format!("base[{}].name", i + 1),
                    format!("{:?}", b.name),
                    "must be non-empty and unique",
                ));
            }
            if let Some(v) = b.position.iter().find(|v| !v.is_finite()) {
                return Err(invalid(
                    format!("base[{}].position", i + 1),
                    v.to_string(),
                    "must be finite",
                ));
            }
            let axis = Vector3::from(b.axis);
            let norm = axis.norm();
            if !(norm.is_finite() && norm > 1e-9) {
                return Err(invalid(
                    format!("base[{}].axis", i + 1),
                    format!("{:?}", b.axis),
                    "must be a finite non-zero vector",
                ));
            }
            bases.push(Base {
                name: b.name.clone(),
                position: Point3::from(b.position),
                axis: Unit::new_normalize(axis),
            });
        }
        check_world_bounds(&file).map_err(|bound| FileError::out_of_bounds(source_name, bound))?;
        let name = name_or_stem(file.name, source_name);
        let solids = solids_of(&bases, &file.solid, source_name)?;
        Ok(World {
            name,
            solids,
            bases,
            envelope: CaptureEnvelope {
                position_tolerance: file.envelope.position_tolerance,
                angle_tolerance: file.envelope.angle_tolerance,
            },
            home: std::array::from_fn(|i| file.home[i]),
            start_roll: file.start_roll,
        })
    }
    pub fn load(name_or_path: &str) -> Result<World, WorldError> {
        load_named(name_or_path, World::preset, World::from_toml_str, |name| {
            WorldError::UnknownWorld { name }
        })
    }
    pub fn base_index(&self, name: &str) -> Option<usize> {
        self.bases.iter().position(|b| b.name == name)
    }
}

/// The physical bounds of `bounds.rs`: names, envelope, positions, separations.
fn check_world_bounds(file: &WorldFile) -> Result<(), bounds::OutOfBounds> {
    let capture = file.envelope.position_tolerance;
    bounds::check_capture_position("envelope.position_tolerance".into(), capture)?;
    bounds::check_capture_angle(
        "envelope.angle_tolerance".into(),
        file.envelope.angle_tolerance,
    )?;
    for (i, b) in file.base.iter().enumerate() {
        let field = |name: &str| format!("base[{}].{name}", i + 1);
        bounds::check_base_name(field("name"), &b.name)?;
        bounds::check_base_position(field("position"), b.position)?;
        for other in &file.base[..i] {
            let distance = (Vector3::from(b.position) - Vector3::from(other.position)).norm();
            bounds::check_base_separation(field("position"), &other.name, distance, capture)?;
        }
    }
    Ok(())
}
