//! nalgebra (ours) to and from glam (rapier's): poses through glamx's own
//! conversions, vectors component by component.
use inchworm_kinematics::Pose;
use nalgebra::Vector3;
use rapier3d_f64::math::{Pose as RapierPose, Vector as RapierVector};

pub fn to_rapier(pose: &Pose) -> RapierPose {
    RapierPose::from(*pose)
}

pub fn from_rapier(pose: &RapierPose) -> Pose {
    Pose::from(*pose)
}

pub fn vector_to_rapier(v: &Vector3<f64>) -> RapierVector {
    RapierVector::new(v.x, v.y, v.z)
}

pub fn vector_from_rapier(v: RapierVector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}
