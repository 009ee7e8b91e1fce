//! Solids, link radii and the clearance queries.
use inchworm_kinematics::solids::{PLATE_HALF_SIDE, PLATE_THICKNESS};
use inchworm_kinematics::{
    ArmEnd, ArmModel, Chain, CollisionModel, FileError, JointVector, ModelError, Obstacle, World,
    WorldError,
};

const DEFAULT_WORLD: &str = include_str!("../../config/worlds/default.toml");

fn with_solid(solid: &str) -> Result<World, WorldError> {
    World::from_toml_str(&format!("{DEFAULT_WORLD}\n[[solid]]\n{solid}"), "test.toml")
}

#[test]
fn every_base_sits_on_a_plate_and_declared_solids_follow() {
    let world = with_solid(
        "name = \"box\"\ncenter = [1.0, 1.0, 1.0]\nhalf_extents = [0.1, 0.2, 0.3]\naxis = [1.0, 0.0, 0.0]",
    )
    .unwrap();
    assert_eq!(world.solids.len(), world.bases.len() + 1);
    for (base, plate) in world.bases.iter().zip(&world.solids) {
        assert_eq!(plate.name, format!("plate of {}", base.name));
        // The plate's top face holds the base point.
        let top = plate.pose.translation.vector
            + plate.pose.rotation * nalgebra::Vector3::z() * plate.half_extents.z;
        assert!((top - base.position.coords).norm() < 1e-12);
        assert_eq!(plate.half_extents.x, PLATE_HALF_SIDE);
        assert_eq!(2.0 * plate.half_extents.z, PLATE_THICKNESS);
    }
    let declared = world.solids.last().unwrap();
    assert_eq!(declared.name, "box");
    let z = declared.pose.rotation * nalgebra::Vector3::z();
    assert!((z - nalgebra::Vector3::x()).norm() < 1e-12);
}

#[test]
fn a_malformed_solid_is_refused_naming_the_field() {
    let err =
        with_solid("name = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [0.1, -0.2, 0.3]")
            .unwrap_err();
    match err {
        WorldError::File(FileError::InvalidField {
            source_name,
            field,
            value,
            ..
        }) => {
            assert_eq!(source_name, "test.toml");
            assert_eq!(field, "solid[1].half_extents");
            assert_eq!(value, "-0.2");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_link_radius_must_be_positive() {
    let text =
        include_str!("../../config/arms/default.toml").replacen("radius = 0.02", "radius = 0.0", 1);
    match ArmModel::from_toml_str(&text, "arm.toml").unwrap_err() {
        ModelError::File(FileError::InvalidField {
            source_name, field, ..
        }) => {
            assert_eq!(source_name, "arm.toml");
            assert_eq!(field, "joint[1].radius");
        }
        other => panic!("{other:?}"),
    }
    let model = ArmModel::preset("seed").unwrap();
    assert!(model.link_radii.iter().all(|r| *r == 0.03));
}

#[test]
fn a_box_around_a_link_is_reported_with_that_link_and_a_clear_pose_is_not() {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let q = JointVector::from(world.home);
    let chain = Chain::new(&model, ArmEnd::End0);
    let root = world.bases[0].frame(world.start_roll);
    let clear = CollisionModel::new(&model, &world, 0.02).clearance(&chain, &root, &q);
    assert!(clear.distance > 0.01, "{clear:?}");

    // A small box on the middle of link 3 (the first long link).
    let mut frames = [inchworm_kinematics::Pose::identity(); 8];
    chain.fk_frames(&q, &mut frames);
    let middle =
        (root * frames[2]).translation.vector * 0.5 + (root * frames[3]).translation.vector * 0.5;
    let world = with_solid(&format!(
        "name = \"probe\"\ncenter = [{}, {}, {}]\nhalf_extents = [0.01, 0.01, 0.01]",
        middle.x, middle.y, middle.z
    ))
    .unwrap();
    let hit = CollisionModel::new(&model, &world, 0.02).clearance(&chain, &root, &q);
    assert_eq!(hit.distance, 0.0);
    assert_eq!(hit.link, 3);
    assert_eq!(hit.obstacle, Obstacle::Solid(world.solids.len() - 1));
}

#[test]
fn a_sweep_through_a_box_is_caught_between_checks_far_apart() {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let root = world.bases[0].frame(world.start_roll);
    let home = JointVector::from(world.home);
    // Turn joint 1 a full half turn: the arm sweeps a circle about the floor axis.
    let path: Vec<JointVector> = (0..=3000)
        .map(|i| {
            let mut q = home;
            q[0] += std::f64::consts::PI * i as f64 / 3000.0;
            q
        })
        .collect();
    let free = CollisionModel::new(&model, &world, 0.02);
    assert!(free.sweep(&chain, &root, path.clone(), 0.01, 0.005).is_ok());
    // A box on the circle that the ends of the path miss.
    let mut halfway = home;
    halfway[0] += std::f64::consts::FRAC_PI_2;
    let mut frames = [inchworm_kinematics::Pose::identity(); 8];
    chain.fk_frames(&halfway, &mut frames);
    let p = (root * frames[4]).translation.vector;
    let world = with_solid(&format!(
        "name = \"post\"\ncenter = [{}, {}, {}]\nhalf_extents = [0.02, 0.02, 0.02]",
        p.x, p.y, p.z
    ))
    .unwrap();
    let blocked = CollisionModel::new(&model, &world, 0.02);
    let err = blocked.sweep(&chain, &root, path, 0.01, 0.005).unwrap_err();
    assert_eq!(err.obstacle, Obstacle::Solid(world.solids.len() - 1));
    assert!(err.distance < 0.01);
}

/// The per-link motion bound the sweep advances by holds: between two joint
/// vectors, no DH frame origin on a link (its far end, and the start of the
/// next) moves farther than that link's bound, from either end as root.
#[test]
fn a_links_motion_never_exceeds_its_bound() {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let collision = CollisionModel::new(&model, &world, 0.02);
    let mut seed = 7u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for base in [ArmEnd::End0, ArmEnd::End1] {
        let chain = Chain::new(&model, base);
        for _ in 0..500 {
            let a = JointVector::from_fn(|_, _| 3.0 * next());
            let b = a + JointVector::from_fn(|_, _| 0.2 * next());
            let bounds = collision.link_displacement_bounds(base, &a, &b);
            let (mut fa, mut fb) = (
                [inchworm_kinematics::Pose::identity(); 8],
                [inchworm_kinematics::Pose::identity(); 8],
            );
            chain.fk_frames(&a, &mut fa);
            chain.fk_frames(&b, &mut fb);
            for k in 1..=7 {
                // Model frame k closes link k; chains from end 1 list frames from the far end.
                let i = if base == ArmEnd::End0 { k } else { 7 - k };
                let moved = (fa[i].translation.vector - fb[i].translation.vector).norm();
                assert!(
                    moved <= bounds[k - 1] + 1e-12,
                    "{base:?}: frame {k} moved {moved}, link {k}'s bound {}",
                    bounds[k - 1]
                );
            }
        }
    }
}
