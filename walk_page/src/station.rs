//! The station as the page draws it: each base with its frame axes and, when
//! the world has them, its solids.
use inchworm_kinematics::{ArmModel, World};
use nalgebra::Vector3;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct StationView {
    pub name: String,
    pub bases: Vec<BaseView>,
    /// The world's solids: the plate under every base, then the declared ones.
    pub solids: Vec<SolidView>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BaseView {
    pub name: String,
    pub position: [f64; 3],
    /// Outward normal (the base frame's z).
    pub axis: [f64; 3],
    /// The base frame's x at roll 0.
    pub x_axis: [f64; 3],
}

/// A solid the page draws as a translucent box, cylinder or sphere.
#[derive(Debug, Clone, Serialize)]
pub struct SolidView {
    pub name: String,
    /// `box`, `cylinder` or `sphere`.
    pub shape: String,
    pub center: [f64; 3],
    /// Box: full sizes along x, y, z; cylinder: [radius, length, 0]; sphere: [radius, 0, 0].
    pub size: [f64; 3],
    /// Cylinder axis (unit); ignored by the other shapes.
    pub axis: [f64; 3],
    /// Box orientation as a quaternion `[x, y, z, w]` (world from box).
    pub rotation: [f64; 4],
}

pub fn station_view(world: &World) -> StationView {
    let array = |v: Vector3<f64>| [v.x, v.y, v.z];
    StationView {
        name: world.name.clone(),
        bases: world
            .bases
            .iter()
            .map(|b| {
                let frame = b.frame(0.0);
                BaseView {
                    name: b.name.clone(),
                    position: array(b.position.coords),
                    axis: array(b.axis.into_inner()),
                    x_axis: array(frame.rotation * Vector3::x()),
                }
            })
            .collect(),
        solids: world
            .solids
            .iter()
            .map(|solid| {
                let t = solid.pose.translation.vector;
                let r = solid.pose.rotation;
                SolidView {
                    name: solid.name.clone(),
                    shape: "box".to_string(),
                    center: [t.x, t.y, t.z],
                    size: array(solid.half_extents * 2.0),
                    axis: [0.0, 0.0, 1.0],
                    rotation: [r.i, r.j, r.k, r.w],
                }
            })
            .collect(),
    }
}

/// The arm as the page needs it: names, limits and a drawing radius.
#[derive(Debug, Clone, Serialize)]
pub struct ArmView {
    pub name: String,
    pub span_m: f64,
    pub joints: Vec<JointView>,
}

#[derive(Debug, Clone, Serialize)]
pub struct JointView {
    pub min: f64,
    pub max: f64,
    pub max_velocity: f64,
}

pub fn arm_view(model: &ArmModel) -> ArmView {
    ArmView {
        name: model.name.clone(),
        span_m: model.span(),
        joints: model
            .limits
            .iter()
            .map(|l| JointView {
                min: l.min,
                max: l.max,
                max_velocity: l.max_velocity,
            })
            .collect(),
    }
}
