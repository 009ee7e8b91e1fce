//! The arm's span: the largest distance between the two end frames over the joint range.
use crate::model::ArmModel;

pub fn span(model: &ArmModel) -> f64 {
    let _ = model;
    todo!()
}
