//! The arm as the page draws it, from the DH model: the polyline of its links
//! (each DH row's `d` along the previous z axis, then its `a` to the next
//! frame origin) and the z axis each joint turns about. Computed here with the
//! kinematics crate's forward kinematics, so the page does no kinematics.
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, JointVector, Pose, World, JOINTS};
use nalgebra::Vector3;

/// Numbers per drawn pose: 15 polyline points then 8 z axes, 3 each.
pub const POSE_NUMBERS: usize = (2 * JOINTS + 1) * 3 + (JOINTS + 1) * 3;

/// The drawn pose for joint vector `q` with DH frame 0 at `world_frame0`:
/// `[o0, e1, o1, e2, o2, ..., e7, o7]` (o_k the origin of DH frame k, e_k =
/// o_(k-1) + d_k z_(k-1)), then `z0..z7`, in world coordinates, rounded to 0.1 mm.
pub fn skeleton(model: &ArmModel, world_frame0: &Pose, q: &[f64; JOINTS]) -> Vec<f64> {
    let chain = Chain::new(model, ArmEnd::End0);
    let mut frames = [Pose::identity(); JOINTS + 1];
    chain.fk_frames(&JointVector::from(*q), &mut frames);
    let world: Vec<Pose> = frames.iter().map(|f| world_frame0 * f).collect();
    let origin = |k: usize| world[k].translation.vector;
    let z = |k: usize| world[k].rotation * Vector3::z();
    let mut out = Vec::with_capacity(POSE_NUMBERS);
    let mut push = |v: Vector3<f64>| out.extend(v.iter().map(|x| (x * 1e4).round() / 1e4));
    push(origin(0));
    for k in 1..=JOINTS {
        push(origin(k - 1) + z(k - 1) * model.rows[k - 1].d);
        push(origin(k));
    }
    for k in 0..=JOINTS {
        push(z(k));
    }
    out
}

/// DH frame 0 in the world when `support` is latched on `base` with `roll`
/// about its axis (the daemon's stance), for joint vector `q`.
pub fn root_from_support(
    model: &ArmModel,
    world: &World,
    support: ArmEnd,
    base: usize,
    roll: f64,
    q: &[f64; JOINTS],
) -> Option<Pose> {
    let support_frame = world.bases.get(base)?.frame(roll) * support.latch_offset();
    Some(match support {
        ArmEnd::End0 => support_frame,
        ArmEnd::End1 => {
            let frame0_to_frame7 = Chain::new(model, ArmEnd::End0).fk(&JointVector::from(*q));
            support_frame * frame0_to_frame7.inverse()
        }
    })
}

/// How the page colours an end's magnet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum MagnetState {
    Off = 0,
    On = 1,
    Latched = 2,
}

pub fn magnet_state(on: bool, latched: bool) -> MagnetState {
    match (on, latched) {
        (_, true) => MagnetState::Latched,
        (true, false) => MagnetState::On,
        (false, false) => MagnetState::Off,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(pose: &[f64], k: usize) -> Vector3<f64> {
        Vector3::new(pose[3 * k], pose[3 * k + 1], pose[3 * k + 2])
    }

    #[test]
    fn the_last_point_is_the_far_end_of_the_model_fk() {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let root = world.bases[0].frame(0.3);
        let q = world.home;
        let pose = skeleton(&model, &root, &q);
        assert_eq!(pose.len(), POSE_NUMBERS);
        let tip = root * Chain::new(&model, ArmEnd::End0).fk(&JointVector::from(q));
        assert!((point(&pose, 14) - tip.translation.vector).norm() < 1e-4);
        assert!((point(&pose, 0) - root.translation.vector).norm() < 1e-4);
    }

    #[test]
    fn a_root_found_from_end_1_puts_end_1_on_its_base() {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let q = [0.2, -0.4, 0.9, -1.1, 0.5, 0.3, -0.2];
        let root = root_from_support(&model, &world, ArmEnd::End1, 1, 0.7, &q).unwrap();
        let pose = skeleton(&model, &root, &q);
        let base = world.bases[1].position.coords;
        assert!((point(&pose, 14) - base).norm() < 1e-4);
        // End 1's z axis points out of the arm, into the base: against the base axis.
        let z7 = point(&pose, 15 + 7);
        assert!((z7 + world.bases[1].axis.into_inner()).norm() < 1e-4);
    }

    #[test]
    fn a_latched_magnet_shows_latched_whatever_the_coil() {
        assert_eq!(magnet_state(true, true), MagnetState::Latched);
        assert_eq!(magnet_state(false, true), MagnetState::Latched);
        assert_eq!(magnet_state(true, false), MagnetState::On);
        assert_eq!(magnet_state(false, false), MagnetState::Off);
    }
}
