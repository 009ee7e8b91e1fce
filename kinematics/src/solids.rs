//! The station's solid surfaces: boxes the arm's links must keep clear of.
//! Every base sits on a plate (a thin box whose top face holds the base
//! point); a world file may declare more (walls, module boxes):
//! ```toml
//! [[solid]]
//! name = "wall panel"
//! center = [0.45, 0.0, 0.3]        # m
//! half_extents = [0.05, 0.3, 0.3]  # m, along the box's own x, y, z
//! axis = [1.0, 0.0, 0.0]           # the box's z axis; optional, default +z
//! ```
use crate::{error::FileError, world::Base, Pose};
use nalgebra::{Translation3, Unit, Vector3};
use serde::Deserialize;

/// Half the side of the square plate under every base (m).
pub const PLATE_HALF_SIDE: f64 = 0.05;
/// Thickness of the plate under every base (m).
pub const PLATE_THICKNESS: f64 = 0.01;

/// A box: `half_extents` along the axes of `pose`, centred on its origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Solid {
    pub name: String,
    pub pose: Pose,
    pub half_extents: Vector3<f64>,
}

impl Solid {
    /// The plate `base` sits on: its top face through the base point, normal
    /// along the base axis.
    pub fn plate_under(base: &Base) -> Solid {
        let mut pose = base.frame(0.0);
        pose.translation = Translation3::from(
            base.position.coords - base.axis.into_inner() * (0.5 * PLATE_THICKNESS),
        );
        Solid {
            name: format!("plate of {}", base.name),
            pose,
            half_extents: Vector3::new(PLATE_HALF_SIDE, PLATE_HALF_SIDE, 0.5 * PLATE_THICKNESS),
        }
    }
}

/// One `[[solid]]` of a world file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SolidEntry {
    name: String,
    center: [f64; 3],
    half_extents: [f64; 3],
    axis: Option<[f64; 3]>,
}

/// The plates under `bases`, then the declared solids, each checked.
pub(crate) fn solids_of(
    bases: &[Base],
    entries: &[SolidEntry],
    source_name: &str,
) -> Result<Vec<Solid>, FileError> {
    let invalid = |field: String, value: String, reason: &str| {
        FileError::invalid(source_name, field, value, reason)
    };
    let mut solids: Vec<Solid> = bases.iter().map(Solid::plate_under).collect();
    for (i, e) in entries.iter().enumerate() {
        let field = |f: &str| format!("solid[{}].{f}", i + 1);
        if e.name.is_empty() || solids.iter().any(|s| s.name == e.name) {
            return Err(invalid(
                field("name"),
                format!("{:?}", e.name),
                "must be non-empty and unique",
            ));
        }
        if let Some(v) = e.center.iter().find(|v| !v.is_finite()) {
            return Err(invalid(field("center"), v.to_string(), "must be finite"));
        }
        if let Some(v) = e
            .half_extents
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return Err(invalid(
                field("half_extents"),
                v.to_string(),
                "must be a positive number",
            ));
        }
        let axis = Vector3::from(e.axis.unwrap_or([0.0, 0.0, 1.0]));
        if !(axis.norm().is_finite() && axis.norm() > 1e-9) {
            return Err(invalid(
                field("axis"),
                format!("{:?}", e.axis),
                "must be a finite non-zero vector",
            ));
        }
        // The same frame rule as a base's: z along the axis, x fixed from it.
        let frame = Base {
            name: e.name.clone(),
            position: e.center.into(),
            axis: Unit::new_normalize(axis),
        }
        .frame(0.0);
        solids.push(Solid {
            name: e.name.clone(),
            pose: frame,
            half_extents: Vector3::from(e.half_extents),
        });
    }
    Ok(solids)
}
