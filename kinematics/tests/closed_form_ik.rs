//! Closed-form IK with a locked end joint, from either end, and the numeric solver.
use inchworm_kinematics::{
    residuals, solve_closed_form, solve_nearest, solve_numeric, ArmEnd, ArmModel, Chain, IkError,
    JointVector, LockedJoint, NumericIkOptions, Pose,
};
use proptest::prelude::*;
use std::f64::consts::PI;

fn joint_vector() -> impl Strategy<Value = JointVector> {
    proptest::array::uniform7(-4.7f64..4.7).prop_map(JointVector::from)
}

fn same_angles(a: &JointVector, b: &JointVector, tolerance: f64) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| {
        let d = (x - y).rem_euclid(2.0 * PI);
        d.min(2.0 * PI - d) < tolerance
    })
}

fn locks(chain: &Chain, q: &JointVector) -> [LockedJoint; 2] {
    let (first, last) = match chain.base {
        ArmEnd::End0 => (0, 6),
        ArmEnd::End1 => (6, 0),
    };
    [LockedJoint::Base(q[first]), LockedJoint::Tip(q[last])]
}

/// One closed-form case for a joint vector: a preset arm, the chain from one
/// of its ends, the pose the vector reaches, and a lock at the base or the tip.
struct Case {
    name: &'static str,
    model: ArmModel,
    chain: Chain,
    target: Pose,
    lock: LockedJoint,
}

/// Every case for `q`: both presets, both ends, both locks.
fn cases(q: &JointVector) -> Vec<Case> {
    let mut out = Vec::new();
    for name in ["default", "seed"] {
        let model = ArmModel::preset(name).unwrap();
        for end in [ArmEnd::End0, ArmEnd::End1] {
            let chain = Chain::new(&model, end);
            let target = chain.fk(q);
            for lock in locks(&chain, q) {
                out.push(Case {
                    name,
                    model: model.clone(),
                    chain,
                    target,
                    lock,
                });
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn every_branch_maps_back_and_the_generating_vector_is_among_them(q in joint_vector()) {
        for Case { name, model, chain, target, lock } in cases(&q) {
            let end = chain.base;
            let wrist = wrist_sine(&chain, &q, lock);
            match solve_closed_form(&chain, &model.limits, &target, lock) {
                Ok(all) => {
                    for branch in all.as_slice() {
                        let (dp, dr) = residuals(&chain, branch, &target);
                        prop_assert!(dp < 1e-9 && dr < 1e-9);
                        prop_assert!(branch.iter().zip(model.limits.iter()).all(|(v, l)| *v >= l.min && *v <= l.max));
                    }
                    if wrist > 1e-3 {
                        prop_assert!(all.as_slice().iter().any(|b| same_angles(b, &q, 1e-6)),
                            "{name} {end:?} {lock:?}: {q} not among {:?}", all.as_slice());
                    }
                }
                Err(e) => prop_assert!(wrist < 1e-3, "{name} {end:?} {lock:?} {q}: {e}"),
            }
        }
    }

    #[test]
    fn nearest_branch_from_a_nearby_vector_is_the_generating_one(q in joint_vector()) {
        let model = ArmModel::preset("default").unwrap();
        for end in [ArmEnd::End0, ArmEnd::End1] {
            let chain = Chain::new(&model, end);
            let target = chain.fk(&q);
            let lock = locks(&chain, &q)[0];
            if wrist_sine(&chain, &q, lock) < 1e-2 {
                continue;
            }
            let previous = q.add_scalar(1e-4);
            let found = solve_nearest(&chain, &model.limits, &target, lock, &previous, 0.001).unwrap();
            prop_assert!((found - q).amax() < 1e-6, "{found} vs {q}");
        }
    }

    #[test]
    fn unreachable_targets_get_a_reason_never_nan(x in -3.0f64..3.0, y in -3.0f64..3.0, z in -3.0f64..3.0, r in proptest::array::uniform3(-PI..PI)) {
        let model = ArmModel::preset("default").unwrap();
        let chain = Chain::new(&model, ArmEnd::End0);
        let target = Pose::new(nalgebra::Vector3::new(x, y, z), nalgebra::Vector3::from(r));
        for lock in [LockedJoint::Base(0.0), LockedJoint::Tip(0.5)] {
            match solve_closed_form(&chain, &model.limits, &target, lock) {
                Ok(all) => prop_assert!(all.as_slice().iter().all(|b| b.iter().all(|v| v.is_finite()))),
                Err(e) => prop_assert!(!format!("{e}").contains("NaN"), "{e}"),
            }
        }
    }
}

/// |sin| of the angle between the wrist axis and the parallel axes, for the
/// free joints left by `lock` (small near the wrist singularity).
fn wrist_sine(chain: &Chain, q: &JointVector, lock: LockedJoint) -> f64 {
    let mut frames = [Pose::identity(); 8];
    chain.fk_frames(q, &mut frames);
    // Parallel joints are model joints 3..5; the last free joint is model 7 (or 1).
    let model_frames = |m: usize| -> nalgebra::Vector3<f64> {
        // DH frame m-1 holds model joint m's axis; chain frames list DH frames from the base.
        let index = match chain.base {
            ArmEnd::End0 => m - 1,
            ArmEnd::End1 => 8 - m,
        };
        frames[index].rotation * nalgebra::Vector3::z()
    };
    let parallel = model_frames(4);
    let locked_is_joint1 = matches!(
        (chain.base, lock),
        (ArmEnd::End0, LockedJoint::Base(_)) | (ArmEnd::End1, LockedJoint::Tip(_))
    );
    let wrist = if locked_is_joint1 {
        model_frames(7)
    } else {
        model_frames(1)
    };
    parallel.cross(&wrist).norm()
}

#[test]
fn a_target_far_beyond_the_span_is_out_of_reach() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let target = Pose::translation(2.0, 0.0, 0.0);
    let err =
        solve_closed_form(&chain, &model.limits, &target, LockedJoint::Base(0.0)).unwrap_err();
    assert!(matches!(err, IkError::BeyondReach { .. }), "{err}");
}

#[test]
fn at_a_wrist_singularity_only_the_regular_branches_are_returned_or_the_reason_is_singular() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    // q6 such that joint 7's axis is parallel to joints 3..5.
    let mut singular = None;
    for q6 in [0.0, PI / 2.0, -PI / 2.0, PI] {
        let q = JointVector::from([0.0, 0.3, 0.4, -0.8, 0.2, q6, 0.1]);
        if wrist_sine(&chain, &q, LockedJoint::Base(0.0)) < 1e-12 {
            singular = Some(q);
            break;
        }
    }
    let q = singular.expect("a singular q6 exists");
    match solve_closed_form(&chain, &model.limits, &chain.fk(&q), LockedJoint::Base(0.0)) {
        Ok(all) => {
            assert!(all.len < 8, "the singular branches are dropped");
            for branch in all.as_slice() {
                assert!(
                    wrist_sine(&chain, branch, LockedJoint::Base(0.0)) > 1e-6,
                    "{branch}"
                );
            }
        }
        Err(err) => assert!(matches!(err, IkError::Singular { .. }), "{err}"),
    }
}

#[test]
fn a_nan_target_is_refused_as_not_finite() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let target = Pose::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(
        solve_closed_form(&chain, &model.limits, &target, LockedJoint::Base(0.0)).unwrap_err(),
        IkError::NotFinite
    );
}

#[test]
fn a_branch_that_moves_too_far_in_one_tick_is_refused() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let q = JointVector::from([0.0, 0.3, 0.4, -0.8, 0.2, 0.7, 0.1]);
    let previous = q.add_scalar(0.05);
    let err = solve_nearest(
        &chain,
        &model.limits,
        &chain.fk(&q),
        LockedJoint::Base(0.0),
        &previous,
        0.001,
    )
    .unwrap_err();
    assert!(matches!(err, IkError::StepTooLarge { .. }), "{err}");
}

#[test]
fn a_lock_outside_the_limits_is_refused() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let err = solve_closed_form(
        &chain,
        &model.limits,
        &Pose::identity(),
        LockedJoint::Base(6.0),
    )
    .unwrap_err();
    assert!(
        matches!(err, IkError::OutsideLimits { joint: 1, .. }),
        "{err}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// A local solver may stall (a singular or limit-bound start); what it
    /// must never do is return a wrong answer or a NaN.
    #[test]
    fn numeric_solver_returns_an_exact_solution_or_says_it_did_not_converge(q in joint_vector(), offset in proptest::array::uniform7(-0.2f64..0.2)) {
        let model = ArmModel::preset("default").unwrap();
        let chain = Chain::new(&model, ArmEnd::End1);
        let target = chain.fk(&q);
        let start = (q + JointVector::from(offset)).map(|v| v.clamp(-4.71, 4.71));
        match solve_numeric(&chain, &model.limits, &target, &start, &NumericIkOptions::default()) {
            Ok(found) => {
                let (dp, dr) = residuals(&chain, &found, &target);
                prop_assert!(dp < 1e-9 && dr < 1e-9, "returned a solution {dp} m / {dr} rad off");
            }
            Err(IkError::NoConvergence { position_residual, rotation_residual, .. }) => {
                prop_assert!(position_residual.is_finite() && rotation_residual.is_finite());
            }
            Err(other) => prop_assert!(false, "unexpected error {other}"),
        }
    }
}

/// Over a fixed, seeded sample of reachable poses and nearby starts, the
/// numeric fallback converges nearly always.
#[test]
fn numeric_solver_converges_from_nearby_starts_on_a_fixed_sample() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End1);
    let mut state: u64 = 0x5eed_1234_abcd_0042;
    let mut uniform = |lo: f64, hi: f64| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    let trials = 300;
    let mut converged = 0;
    for _ in 0..trials {
        let q = JointVector::from_fn(|_, _| uniform(-4.5, 4.5));
        let start = JointVector::from_fn(|i, _| (q[i] + uniform(-0.2, 0.2)).clamp(-4.71, 4.71));
        let target = chain.fk(&q);
        if let Ok(found) = solve_numeric(
            &chain,
            &model.limits,
            &target,
            &start,
            &NumericIkOptions::default(),
        ) {
            let (dp, dr) = residuals(&chain, &found, &target);
            assert!(dp < 1e-9 && dr < 1e-9);
            converged += 1;
        }
    }
    assert!(
        converged * 100 >= trials * 95,
        "converged {converged} of {trials}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// `solve_nearest` checks branches lazily, nearest first: its answer must
    /// be the nearest (wrapped to `previous`) of all the branches that
    /// `solve_closed_form` returns, from any start, not only a nearby one.
    #[test]
    fn nearest_is_the_closest_of_all_branches_from_any_previous(q in joint_vector(), previous in joint_vector()) {
        for Case { name, model, chain, target, lock } in cases(&q) {
            let end = chain.base;
            let Ok(all) = solve_closed_form(&chain, &model.limits, &target, lock) else {
                continue;
            };
            let wrap = |b: &JointVector| JointVector::from_fn(|j, _| {
                let (lo, hi) = (model.limits[j].min, model.limits[j].max);
                (-2..=2)
                    .map(|k| b[j] + 2.0 * PI * f64::from(k))
                    .filter(|v| *v >= lo && *v <= hi)
                    .min_by(|x, y| (x - previous[j]).abs().total_cmp(&(y - previous[j]).abs()))
                    .unwrap_or(b[j])
            });
            let best = all
                .as_slice()
                .iter()
                .map(wrap)
                .map(|w| (w - previous).norm_squared())
                .fold(f64::INFINITY, f64::min);
            let found = solve_nearest(&chain, &model.limits, &target, lock, &previous, 1e3).unwrap();
            prop_assert!((found - previous).norm_squared() <= best + 1e-12, "{name} {end:?} {lock:?}");
            let (dp, dr) = residuals(&chain, &found, &target);
            prop_assert!(dp < 1e-9 && dr < 1e-9);
        }
    }
}

fn rounded_to_six_decimals(pose: &Pose) -> Pose {
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let t = pose.translation.vector;
    let (rx, ry, rz) = pose.rotation.euler_angles();
    Pose::from_parts(
        nalgebra::Translation3::new(round(t.x), round(t.y), round(t.z)),
        nalgebra::UnitQuaternion::from_euler_angles(round(rx), round(ry), round(rz)),
    )
}

/// `armctl fk 0 0 0 0 0 0 0` prints the straight arm's pose with six
/// decimals; `armctl ik --lock 7=0` of that text is at the singularity
/// (the wrist point on the first free joint's axis), never out of reach.
#[test]
fn the_straight_arms_pose_as_fk_prints_it_is_singular_never_out_of_reach() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let exact = chain.fk(&JointVector::zeros());
    let printed = rounded_to_six_decimals(&exact);
    for lock in [LockedJoint::Tip(0.0), LockedJoint::Base(0.0)] {
        let found = solve_closed_form(&chain, &model.limits, &exact, lock).expect("FK's own pose");
        assert!(found.len > 0);
        match solve_closed_form(&chain, &model.limits, &printed, lock) {
            Ok(found) => assert!(found.len > 0),
            Err(e @ IkError::Singular { .. }) => {
                assert!(e.to_string().contains("elbow singularity"), "{e}")
            }
            Err(e) => panic!("{lock:?}: the printed FK pose is refused as {e}"),
        }
    }
}

/// A wrist point nearer the first free joint's axis than the arm's offsets
/// allow says both distances, and no `inf`.
#[test]
fn a_wrist_point_too_near_the_axis_says_how_near_it_may_come() {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let at_origin = Pose::identity();
    let e =
        solve_closed_form(&chain, &model.limits, &at_origin, LockedJoint::Tip(0.0)).unwrap_err();
    let IkError::WristNearAxis {
        distance,
        min_distance,
    } = e
    else {
        panic!("{e}")
    };
    assert!(distance < min_distance, "{e}");
    let text = e.to_string();
    assert!(
        text.contains(&format!("{distance:.4} m from the axis"))
            && text.contains(&format!("nearer than {min_distance:.4} m"))
            && !text.contains("inf"),
        "{text}"
    );
}
