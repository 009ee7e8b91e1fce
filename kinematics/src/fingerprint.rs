//! Content fingerprints of the arm model and the world, so that two processes can check
//! at connect that they run the same ones (a name says nothing: an edited `default`
//! world still calls itself `default`).
//!
//! The fingerprint is FNV-1a (64 bit) over the value's `Debug` text. `Debug` prints every
//! field, floats in their shortest round-trip form, so any change of any field (a DH
//! value, a limit, a base moved by a micrometre, a field added later) changes it, and
//! equal values give equal fingerprints in every process of one build. Computed at
//! start-up only (it formats, so it allocates).
use crate::{ArmModel, World};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(FNV_OFFSET, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(FNV_PRIME)
    })
}

/// Fingerprint of an arm model (every DH value, limit and property).
pub fn arm_fingerprint(model: &ArmModel) -> u64 {
    nonzero(fnv1a(format!("{model:?}").as_bytes()))
}

/// Fingerprint of a world (every base, the envelope, the start).
pub fn world_fingerprint(world: &World) -> u64 {
    nonzero(fnv1a(format!("{world:?}").as_bytes()))
}

/// One fingerprint for the pair, as carried in `Setpoint`/`Feedback::setup_fingerprint`
/// (0 on the wire means "not stated", so this is never 0).
pub fn setup_fingerprint(model: &ArmModel, world: &World) -> u64 {
    let arm = arm_fingerprint(model).to_le_bytes();
    let world = world_fingerprint(world).to_le_bytes();
    let mut both = [0u8; 16];
    both[..8].copy_from_slice(&arm);
    both[8..].copy_from_slice(&world);
    nonzero(fnv1a(&both))
}

fn nonzero(hash: u64) -> u64 {
    hash.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    fn default_pair() -> (ArmModel, World) {
        (
            ArmModel::preset("default").expect("preset"),
            World::preset("default").expect("preset"),
        )
    }

    #[test]
    fn equal_setups_have_equal_fingerprints() {
        let (arm, world) = default_pair();
        let (arm2, world2) = default_pair();
        assert_eq!(
            setup_fingerprint(&arm, &world),
            setup_fingerprint(&arm2, &world2)
        );
        assert_ne!(setup_fingerprint(&arm, &world), 0);
    }

    #[test]
    fn a_base_moved_by_two_centimetres_changes_the_world_fingerprint_only() {
        let (arm, world) = default_pair();
        let mut moved = world.clone();
        let wall = &mut moved.bases[1];
        wall.position = Point3::new(wall.position.x + 0.02, wall.position.y, wall.position.z);
        assert_eq!(
            moved.name, world.name,
            "the name alone cannot tell them apart"
        );
        assert_ne!(world_fingerprint(&world), world_fingerprint(&moved));
        assert_eq!(arm_fingerprint(&arm), arm_fingerprint(&arm));
        assert_ne!(
            setup_fingerprint(&arm, &world),
            setup_fingerprint(&arm, &moved)
        );
    }

    #[test]
    fn another_arm_changes_the_arm_fingerprint() {
        let (arm, world) = default_pair();
        let seed = ArmModel::preset("seed").expect("preset");
        assert_ne!(arm_fingerprint(&arm), arm_fingerprint(&seed));
        assert_ne!(
            setup_fingerprint(&arm, &world),
            setup_fingerprint(&seed, &world)
        );
        let mut slower = arm.clone();
        slower.limits[3].max_velocity *= 0.5;
        assert_ne!(arm_fingerprint(&arm), arm_fingerprint(&slower));
    }
}
