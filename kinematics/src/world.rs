//! The world of docking bases: geometry shared by the daemon (planning) and
//! the backends (latching). Loaded from TOML or a built-in preset.
use crate::{error::WorldError, Pose};
use nalgebra::{Point3, Unit, Vector3};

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
    pub fn frame(&self, roll: f64) -> Pose {
        let _ = roll;
        todo!()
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
}

impl World {
    pub fn preset(name: &str) -> Option<World> {
        let _ = name;
        todo!()
    }
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<World, WorldError> {
        let _ = (text, source_name);
        todo!()
    }
    pub fn load(name_or_path: &str) -> Result<World, WorldError> {
        let _ = name_or_path;
        todo!()
    }
    pub fn base_index(&self, name: &str) -> Option<usize> {
        self.bases.iter().position(|b| b.name == name)
    }
}
