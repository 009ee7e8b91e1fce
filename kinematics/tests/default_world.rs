//! The default station is walkable by the default arm.
use inchworm_kinematics::{
    solve_closed_form, solve_nearest, ArmEnd, ArmModel, Base, CartesianQuintic, Chain, JointVector,
    LockedJoint, Pose, World,
};
use nalgebra::Translation3;
use std::f64::consts::PI;

const APPROACH: f64 = 0.05;

fn setup() -> (ArmModel, World) {
    (
        ArmModel::preset("default").unwrap(),
        World::preset("default").unwrap(),
    )
}

/// The support end for the step from bases[i] to bases[i + 1]: End0 on the
/// first base, then alternating.
fn support_end(i: usize) -> ArmEnd {
    if i.is_multiple_of(2) {
        ArmEnd::End0
    } else {
        ArmEnd::End1
    }
}

fn targets(
    support: &Base,
    support_end: ArmEnd,
    support_roll: f64,
    target: &Base,
    roll: f64,
) -> (Pose, Pose) {
    let world_support = support.frame(support_roll) * support_end.latch_offset();
    let swing = support_end.other();
    let latch = world_support.inverse() * target.frame(roll) * swing.latch_offset();
    let pre = world_support.inverse()
        * Translation3::from(target.axis.into_inner() * APPROACH)
        * target.frame(roll)
        * swing.latch_offset();
    (latch, pre)
}

/// The step from `from` to `to` of the default walk: the support end, its
/// chain, and the support's roll (the world's start roll on the first base,
/// 0 after).
struct Hop<'w> {
    from: &'w Base,
    to: &'w Base,
    chain: Chain,
    support_roll: f64,
}

/// Every step of the walk over the world's bases in order.
fn hops<'w>(model: &ArmModel, world: &'w World) -> Vec<Hop<'w>> {
    (0..world.bases.len() - 1)
        .map(|i| Hop {
            from: &world.bases[i],
            to: &world.bases[i + 1],
            chain: Chain::new(model, support_end(i)),
            support_roll: if i == 0 { world.start_roll } else { 0.0 },
        })
        .collect()
}

impl Hop<'_> {
    /// The latch and pre-approach poses on `to` at `roll`, in the support's frame.
    fn targets(&self, roll: f64) -> (Pose, Pose) {
        targets(self.from, self.chain.base, self.support_roll, self.to, roll)
    }
}

fn grid(n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| -PI + 2.0 * PI * i as f64 / n as f64)
}

#[test]
fn default_world_has_three_bases_and_the_second_axis_is_orthogonal_to_the_first() {
    let (_, world) = setup();
    assert!(world.bases.len() >= 3);
    assert!(world.bases[0].axis.dot(&world.bases[1].axis).abs() < 1e-12);
    assert_eq!(world.base_index("wall"), Some(1));
}

#[test]
fn base_frame_has_z_along_the_axis_and_turns_with_roll() {
    let (_, world) = setup();
    for base in &world.bases {
        let frame = base.frame(0.7);
        assert!((frame.rotation * nalgebra::Vector3::z() - base.axis.into_inner()).norm() < 1e-12);
        let x0 = base.frame(0.0).rotation * nalgebra::Vector3::x();
        let x1 = frame.rotation * nalgebra::Vector3::x();
        assert!((x0.dot(&x1) - 0.7f64.cos()).abs() < 1e-12);
    }
}

#[test]
fn home_is_within_limits_and_keeps_end1_away_from_every_base() {
    let (model, world) = setup();
    let home = JointVector::from(world.home);
    for (j, l) in model.limits.iter().enumerate() {
        assert!(home[j] >= l.min && home[j] <= l.max);
    }
    let world_end1 =
        world.bases[0].frame(world.start_roll) * Chain::new(&model, ArmEnd::End0).fk(&home);
    for base in &world.bases {
        let distance = (world_end1.translation.vector - base.position.coords).norm();
        assert!(
            distance >= 0.1,
            "end 1 at home is {distance:.3} m from {}",
            base.name
        );
    }
}

#[test]
fn latch_and_pre_approach_poses_of_each_next_base_are_reachable_from_the_support() {
    let (model, world) = setup();
    for hop in hops(&model, &world) {
        let chain = &hop.chain;
        let mut found = 0;
        for roll in grid(8) {
            let (latch, pre) = hop.targets(roll);
            for lock in grid(8) {
                let lock = LockedJoint::Base(lock);
                if solve_closed_form(chain, &model.limits, &latch, lock).is_ok()
                    && solve_closed_form(chain, &model.limits, &pre, lock).is_ok()
                {
                    found += 1;
                }
            }
        }
        assert!(
            found > 0,
            "{} -> {} unreachable",
            hop.from.name,
            hop.to.name
        );
    }
}

#[test]
fn latch_pose_is_reachable_from_the_first_base_at_the_start_roll() {
    let (model, world) = setup();
    let first = &hops(&model, &world)[0];
    assert_eq!(first.chain.base, ArmEnd::End0);
    assert_eq!(first.support_roll, world.start_roll);
    let (latch, _) = first.targets(0.0);
    assert!(solve_closed_form(
        &first.chain,
        &model.limits,
        &latch,
        LockedJoint::Base(world.home[0])
    )
    .is_ok());
}

#[test]
fn per_tick_ik_tracks_every_approach_line_at_one_kilohertz() {
    let (model, world) = setup();
    let dt = 0.001;
    for hop in hops(&model, &world) {
        let chain = &hop.chain;
        let mut tracked = false;
        'search: for roll in grid(8) {
            let (latch, pre) = hop.targets(roll);
            for lock_value in grid(8) {
                let lock = LockedJoint::Base(lock_value);
                let Ok(start) = solve_closed_form(chain, &model.limits, &pre, lock) else {
                    continue;
                };
                let line = CartesianQuintic::new(pre, latch, 1.0);
                for branch in start.as_slice() {
                    let mut q: JointVector = *branch;
                    let ok = (1..=1000).all(|tick| {
                        match solve_nearest(
                            chain,
                            &model.limits,
                            &line.eval(tick as f64 * dt),
                            lock,
                            &q,
                            dt,
                        ) {
                            Ok(next) => {
                                q = next;
                                true
                            }
                            Err(_) => false,
                        }
                    });
                    if ok {
                        tracked = true;
                        break 'search;
                    }
                }
            }
        }
        assert!(
            tracked,
            "no smooth approach {} -> {}",
            hop.from.name, hop.to.name
        );
    }
}

#[test]
fn a_malformed_world_is_refused_naming_the_field() {
    let text = include_str!("../../config/worlds/default.toml")
        .replace("home = [0.0, 0.3,", "home = [0.3,");
    let err = World::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.toml") && err.contains("home"), "{err}");
    let text = include_str!("../../config/worlds/default.toml").replace("start_roll", "strat_roll");
    let err = World::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("strat_roll"), "{err}");
}
