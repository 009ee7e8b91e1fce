//! Forward kinematics, the reversed chain and the URDF cross-check.
use inchworm_kinematics::{urdf::to_urdf, ArmEnd, ArmModel, Chain, JointVector, Pose, JOINTS};
use proptest::prelude::*;
use proptest::strategy::ValueTree;

fn seed() -> ArmModel {
    ArmModel::preset("seed").unwrap()
}

fn joint_vector() -> impl Strategy<Value = JointVector> {
    proptest::array::uniform7(-4.7f64..4.7).prop_map(JointVector::from)
}

fn pose_distance(a: &Pose, b: &Pose) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

#[test]
fn seed_arm_at_zero_puts_the_far_end_at_minus_point_three_zero_one() {
    let pose = Chain::new(&seed(), ArmEnd::End0).fk(&JointVector::zeros());
    let p = pose.translation.vector;
    assert!(
        (p.x + 0.3).abs() < 1e-12 && p.y.abs() < 1e-12 && (p.z - 1.0).abs() < 1e-12,
        "{p}"
    );
}

#[test]
fn latch_offset_of_end1_flips_z() {
    let z = ArmEnd::End1.latch_offset().rotation * nalgebra::Vector3::z();
    assert!((z + nalgebra::Vector3::z()).norm() < 1e-12);
    assert_eq!(ArmEnd::End0.latch_offset(), Pose::identity());
}

#[test]
fn the_last_dh_offset_moves_the_end1_frame_outward_along_its_z() {
    // d7 > 0: DH frame 7 lies d7 beyond DH frame 6 along z6 = z7.
    let model = seed();
    let mut frames = [Pose::identity(); JOINTS + 1];
    let q = JointVector::from([0.3, -0.4, 0.5, 0.6, -0.7, 0.8, 0.9]);
    Chain::new(&model, ArmEnd::End0).fk_frames(&q, &mut frames);
    let z7 = frames[7].rotation * nalgebra::Vector3::z();
    let step = frames[7].translation.vector - frames[6].translation.vector;
    assert!((step - z7 * model.rows[6].d).norm() < 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn fk_of_the_end1_chain_inverts_the_end0_chain(q in joint_vector()) {
        for model in [seed(), ArmModel::preset("default").unwrap()] {
            let forward = Chain::new(&model, ArmEnd::End0).fk(&q);
            let reversed = Chain::new(&model, ArmEnd::End1).fk(&q);
            let (dp, dr) = pose_distance(&(forward * reversed), &Pose::identity());
            prop_assert!(dp < 1e-12 && dr < 1e-12, "{} {}", dp, dr);
        }
    }

    #[test]
    fn fk_frames_start_at_identity_and_end_at_fk_from_both_ends(q in joint_vector()) {
        let model = seed();
        for end in [ArmEnd::End0, ArmEnd::End1] {
            let chain = Chain::new(&model, end);
            let mut frames = [Pose::identity(); JOINTS + 1];
            chain.fk_frames(&q, &mut frames);
            prop_assert_eq!(frames[0], Pose::identity());
            let (dp, dr) = pose_distance(&frames[JOINTS], &chain.fk(&q));
            prop_assert!(dp < 1e-12 && dr < 1e-12);
        }
        // The End1 chain lists the same DH frames in reverse order.
        let mut forward = [Pose::identity(); JOINTS + 1];
        let mut reversed = [Pose::identity(); JOINTS + 1];
        Chain::new(&model, ArmEnd::End0).fk_frames(&q, &mut forward);
        Chain::new(&model, ArmEnd::End1).fk_frames(&q, &mut reversed);
        let end1_in_end0 = forward[JOINTS];
        for k in 0..=JOINTS {
            let (dp, dr) = pose_distance(&(end1_in_end0 * reversed[k]), &forward[JOINTS - k]);
            prop_assert!(dp < 1e-12 && dr < 1e-12, "frame {} off by {} {}", k, dp, dr);
        }
    }
}

fn k_chain(model: &ArmModel) -> k::SerialChain<f64> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("arm.urdf");
    std::fs::write(&path, to_urdf(model)).unwrap();
    let chain = k::Chain::<f64>::from_urdf_file(&path).unwrap();
    k::SerialChain::try_new(chain).expect("the URDF is a serial chain")
}

#[test]
fn exported_urdf_loaded_by_the_k_crate_gives_the_same_fk() {
    for model in [seed(), ArmModel::preset("default").unwrap()] {
        let arm = k_chain(&model);
        assert_eq!(arm.dof(), JOINTS);
        let chain = Chain::new(&model, ArmEnd::End0);
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        for _ in 0..200 {
            let q = joint_vector().new_tree(&mut runner).unwrap().current();
            arm.set_joint_positions(q.as_slice()).unwrap();
            let theirs = arm.end_transform();
            let ours = chain.fk(&q);
            let t = theirs.translation.vector;
            let dp = (nalgebra::Vector3::new(t.x, t.y, t.z) - ours.translation.vector).norm();
            let qk = theirs.rotation.coords;
            let theirs_rotation = nalgebra::UnitQuaternion::from_quaternion(
                nalgebra::Quaternion::new(qk.w, qk.x, qk.y, qk.z),
            );
            let dr = theirs_rotation.angle_to(&ours.rotation);
            assert!(dp < 1e-9 && dr < 1e-9, "q {q}: {dp} {dr}");
        }
    }
}
