//! Export the arm as URDF.
use crate::model::ArmModel;

pub fn to_urdf(model: &ArmModel) -> String {
    let _ = model;
    todo!()
}
