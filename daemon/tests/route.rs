//! Routes over the bases: every step chained from where the one before ends,
//! and a base no step reaches refused naming the nearest reachable base.
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::route::RouteError;
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::PlanError;
use inchworm_planner::testing;
use std::cell::Cell;

#[test]
fn a_route_chains_its_steps_and_a_far_base_names_the_nearest_reachable_one() {
    let model = ArmModel::preset("default").unwrap();
    let text = format!(
        "{}\n[[base]]\nname = \"far\"\nposition = [2.0, 0.0, 0.3]\naxis = [-1.0, 0.0, 0.0]\n",
        include_str!("../../config/worlds/default.toml")
    );
    let world = World::from_toml_str(&text, "far.toml").unwrap();
    let p = testing::planner(&model, &world);
    let start = Stance::initial(&world);
    let q = JointVector::from_column_slice(&world.home);

    let ceiling = world.base_index("ceiling").unwrap();
    let route = p.route(start, q, ceiling).unwrap();
    assert_eq!(route.bases().last(), Some(&ceiling));
    let (mut stance, mut joints) = (start, q);
    for step in &route.steps {
        assert_eq!(
            step.before, stance,
            "each step starts where the one before ends"
        );
        assert_eq!(step.start_q, joints);
        (stance, joints) = (step.after, step.latch_q);
    }
    assert!(
        p.route(start, q, 0).unwrap().steps.is_empty(),
        "an end holds it"
    );
    assert!(route.step_plans >= route.steps.len());
    // armd plans `walk --to` as a walk of the route's bases, and gets the same steps.
    let walk = p.plan_walk(start, q, &route.bases()).unwrap();
    assert_eq!(walk.len(), route.steps.len());
    for (i, step) in route.steps.iter().enumerate() {
        assert_eq!(walk.step(i), Some(step), "step {i} planned again the same");
    }

    let far = world.base_index("far").unwrap();
    match p.route(start, q, far) {
        Err(RouteError::Unreachable {
            base,
            nearest,
            reason,
            ..
        }) => {
            assert_eq!(base, "far");
            assert_eq!(
                nearest, "wall",
                "the wall is the reachable base nearest to it"
            );
            assert!(matches!(*reason, PlanError::BeyondSpan { .. }), "{reason}");
        }
        other => panic!("a base 1.6 m from every other is unreachable: {other:?}"),
    }
}

#[test]
fn a_stop_check_ends_a_route_search_and_a_walk_plan_between_two_steps() {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let p = testing::planner(&model, &world);
    let start = Stance::initial(&world);
    let q = JointVector::from_column_slice(&world.home);
    let ceiling = world.base_index("ceiling").unwrap();
    match p.route_unless(start, q, ceiling, &|| true) {
        Err(RouteError::Stopped { base, plans }) => {
            assert_eq!(base, "ceiling");
            assert_eq!(plans, 0, "asked before the first step plan");
        }
        other => panic!("a stopped search ends stopped: {other:?}"),
    }
    assert!(p.route(start, q, ceiling).is_ok());

    // The check is asked before every step plan; it answers true at the second.
    let asked = Cell::new(0);
    let second = || {
        asked.set(asked.get() + 1);
        asked.get() > 1
    };
    asked.set(0);
    // The demo walk: two steps.
    let bases = [world.base_index("wall").unwrap(), ceiling];
    assert_eq!(
        p.plan_walk_unless(start, q, &bases, &second).unwrap_err(),
        PlanError::Stopped
    );
    assert_eq!(asked.get(), 2, "the walk stopped before its second step");
    assert!(p.plan_walk_unless(start, q, &bases, &|| false).is_ok());
}
