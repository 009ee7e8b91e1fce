//! The capture envelope test: is an arm end close enough to a base, and
//! aligned well enough with its axis, for the base's electromagnet to hold it?
use crate::{ArmEnd, Base, CaptureEnvelope, Pose, World};
use nalgebra::Vector3;

/// How far an end is from a base's latch frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureOffset {
    /// Distance between the end's latch point and the base position (m).
    pub distance: f64,
    /// Angle between the end's approach axis and the base axis (rad).
    pub angle: f64,
}

impl CaptureOffset {
    /// Inside the envelope: both offsets within their tolerances.
    pub fn is_inside(&self, envelope: &CaptureEnvelope) -> bool {
        self.distance <= envelope.position_tolerance && self.angle <= envelope.angle_tolerance
    }
}

/// The offset of `end`, with its frame at `end_pose` in the world, from
/// `base`. A latched end satisfies
/// `end_pose = base.frame(roll) * end.latch_offset()` for some roll, so the
/// frame the base would have is `end_pose * latch_offset⁻¹`: its origin is
/// compared with the base position and its z axis (the approach axis) with
/// the base axis. Roll about the axis is free.
pub fn capture_offset(end: ArmEnd, end_pose: &Pose, base: &Base) -> CaptureOffset {
    let implied_base_frame = end_pose * end.latch_offset().inverse();
    let origin = implied_base_frame.translation.vector;
    let approach_axis = implied_base_frame.rotation * Vector3::z();
    let distance = (origin - base.position.coords).norm();
    let cos = approach_axis.dot(base.axis.as_ref()).clamp(-1.0, 1.0);
    CaptureOffset {
        distance,
        angle: cos.acos(),
    }
}

/// The base whose envelope holds `end` at `end_pose`, nearest first, skipping
/// `occupied` (the base the other end is latched to: a base never holds two
/// ends).
pub fn capturing_base(
    world: &World,
    end: ArmEnd,
    end_pose: &Pose,
    occupied: Option<usize>,
) -> Option<usize> {
    world
        .bases
        .iter()
        .enumerate()
        .filter(|(index, _)| Some(*index) != occupied)
        .map(|(index, base)| (index, capture_offset(end, end_pose, base)))
        .filter(|(_, offset)| offset.is_inside(&world.envelope))
        .min_by(|a, b| a.1.distance.total_cmp(&b.1.distance))
        .map(|(index, _)| index)
}
