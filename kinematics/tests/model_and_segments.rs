//! Model loading, the span, and quintic segments.
use inchworm_kinematics::{
    ArmModel, CartesianQuintic, FileError, JointQuintic, JointState, JointVector, ModelError, Pose,
    ScalarQuintic, World, WorldError,
};
use proptest::prelude::*;

const SEED_TOML: &str = include_str!("../../config/arms/seed.toml");

#[test]
fn default_arm_span_is_at_most_eighty_centimetres_and_seed_span_is_about_1_32() {
    let default = ArmModel::preset("default").unwrap().span();
    let seed = ArmModel::preset("seed").unwrap().span();
    println!("span default {default:.4} m, seed {seed:.4} m");
    assert!(default <= 0.80, "{default}");
    assert!((seed - 1.32).abs() < 0.01, "{seed}");
}

#[test]
fn load_takes_a_preset_name_or_a_file_and_refuses_an_unknown_arm() {
    assert_eq!(ArmModel::load("seed").unwrap().name, "seed");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    std::fs::write(&path, SEED_TOML.replace("name = \"seed\"\n", "")).unwrap();
    let model = ArmModel::load(path.to_str().unwrap()).unwrap();
    assert_eq!(model.name, "mine");
    assert_eq!(model.rows, ArmModel::preset("seed").unwrap().rows);
    assert!(matches!(
        ArmModel::load("nonesuch"),
        Err(ModelError::UnknownArm { .. })
    ));
}

#[test]
fn a_path_that_exists_but_cannot_be_read_is_a_read_error_naming_it_for_arm_and_world() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().to_str().unwrap();
    match ArmModel::load(path) {
        Err(ModelError::File(FileError::Read { source_name, .. })) => {
            assert_eq!(source_name, path)
        }
        other => panic!("{other:?}"),
    }
    match World::load(path) {
        Err(WorldError::File(FileError::Read { source_name, .. })) => {
            assert_eq!(source_name, path)
        }
        other => panic!("{other:?}"),
    }
    let missing = dir.path().join("nonesuch.toml");
    assert!(matches!(
        World::load(missing.to_str().unwrap()),
        Err(WorldError::UnknownWorld { name }) if name == missing.to_str().unwrap()
    ));
    let world = dir.path().join("mine.toml");
    std::fs::write(&world, include_str!("../../config/worlds/default.toml")).unwrap();
    let names = |w: World| w.bases.into_iter().map(|b| b.name).collect::<Vec<_>>();
    assert_eq!(
        names(World::load(world.to_str().unwrap()).unwrap()),
        names(World::preset("default").unwrap())
    );
}

fn refused(text: &str) -> String {
    ArmModel::from_toml_str(text, "arm.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn a_malformed_arm_file_is_refused_naming_file_field_and_value() {
    let cut = SEED_TOML.rfind("[[joint]]").unwrap();
    let six_rows = refused(&SEED_TOML[..cut]);
    assert!(
        six_rows.contains("arm.toml") && six_rows.contains("joint") && six_rows.contains("6 rows"),
        "{six_rows}"
    );
    let nan = refused(&SEED_TOML.replacen("a = 0.5", "a = nan", 1));
    assert!(nan.contains("joint[3].a") && nan.contains("NaN"), "{nan}");
    let inverted = refused(&SEED_TOML.replacen("min = -4.71", "min = 5.0", 1));
    assert!(
        inverted.contains("joint[1].min") && inverted.contains('5'),
        "{inverted}"
    );
    let unknown = refused(&SEED_TOML.replacen("sign = 1.0", "sign = 1.0\nlength = 2.0", 1));
    assert!(
        unknown.contains("arm.toml") && unknown.contains("length"),
        "{unknown}"
    );
    let sign = refused(&SEED_TOML.replacen("sign = 1.0", "sign = 0.5", 1));
    assert!(
        sign.contains("joint[1].sign") && sign.contains("0.5"),
        "{sign}"
    );
}

fn state() -> impl Strategy<Value = [f64; 3]> {
    (-3.0f64..3.0, -0.5f64..0.5, -1.0f64..1.0).prop_map(|(p, v, a)| [p, v, a])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn scalar_quintic_meets_its_boundary_conditions(start in state(), end in state(), duration in 0.1f64..10.0) {
        let s = ScalarQuintic::new(start, end, duration);
        for (got, want) in s.eval(0.0).iter().zip(start.iter()).chain(s.eval(duration).iter().zip(end.iter())) {
            prop_assert!((got - want).abs() < 1e-9 * (1.0 + want.abs()), "{} vs {}", got, want);
        }
    }

    #[test]
    fn shortest_joint_quintic_respects_the_limits_it_was_sized_for(
        a in proptest::array::uniform7(-4.0f64..4.0),
        b in proptest::array::uniform7(-4.0f64..4.0),
        v in proptest::array::uniform7(-0.15f64..0.15),
        fraction in 0.2f64..1.0,
    ) {
        let limits = ArmModel::preset("default").unwrap().limits;
        let start = JointState::at_rest(JointVector::from(a));
        let end = JointState { q: JointVector::from(b), qd: JointVector::from(v), qdd: JointVector::zeros() };
        for end in [JointState::at_rest(end.q), end] {
            let segment = JointQuintic::shortest(&start, &end, &limits, fraction);
            let last = segment.eval(segment.duration);
            prop_assert!((last.q - end.q).amax() < 1e-9 && (last.qd - end.qd).amax() < 1e-9);
            for i in 0..=400 {
                let s = segment.eval(segment.duration * i as f64 / 400.0);
                for (j, limit) in limits.iter().enumerate() {
                    prop_assert!(s.qd[j].abs() <= limit.max_velocity * fraction * (1.0 + 1e-6));
                    prop_assert!(s.qdd[j].abs() <= limit.max_acceleration * fraction * (1.0 + 1e-6));
                }
            }
        }
    }
}

#[test]
fn rest_to_rest_quintic_peaks_match_the_closed_form() {
    let s = ScalarQuintic::new([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], 4.0);
    assert!((s.peak_velocity() - 1.875 * 2.0 / 4.0).abs() < 1e-9);
    assert!((s.peak_acceleration() - 5.7735 * 2.0 / 16.0).abs() < 1e-4);
}

#[test]
fn cartesian_quintic_moves_on_a_straight_line_and_slerps_within_its_bounds() {
    let start = Pose::new(
        nalgebra::Vector3::new(0.1, 0.2, 0.3),
        nalgebra::Vector3::new(0.0, 0.0, 0.2),
    );
    let end = Pose::new(
        nalgebra::Vector3::new(0.1, 0.2, 0.35),
        nalgebra::Vector3::new(0.3, 0.0, 0.2),
    );
    let segment = CartesianQuintic::shortest(start, end, 0.05, 0.1, 0.2, 0.4);
    let mid = segment.eval(segment.duration() / 2.0);
    assert!((mid.translation.vector - nalgebra::Vector3::new(0.1, 0.2, 0.325)).norm() < 1e-12);
    assert!(
        segment
            .eval(segment.duration())
            .rotation
            .angle_to(&end.rotation)
            < 1e-12
    );
    assert!(segment.eval(-1.0).translation.vector == start.translation.vector);
    for i in 0..=200 {
        let (v, w) = segment.speeds(segment.duration() * i as f64 / 200.0);
        assert!(v <= 0.05 + 1e-9 && w <= 0.2 + 1e-9);
    }
}
