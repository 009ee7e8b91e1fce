//! Routes over the bases: every step chained from where the one before ends,
//! and a base no step reaches refused naming the nearest reachable base.
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::route::RouteError;
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{PlanError, Planner};
use inchworm_planner::tuning::StepTuning;

fn planner<'a>(model: &'a ArmModel, world: &'a World, tuning: &'a StepTuning) -> Planner<'a> {
    Planner {
        model,
        world,
        tuning,
        dt: 1e-3,
    }
}

#[test]
fn a_route_chains_its_steps_and_a_far_base_names_the_nearest_reachable_one() {
    let model = ArmModel::preset("default").unwrap();
    let text = format!(
        "{}\n[[base]]\nname = \"far\"\nposition = [2.0, 0.0, 0.3]\naxis = [-1.0, 0.0, 0.0]\n",
        include_str!("../../config/worlds/default.toml")
    );
    let world = World::from_toml_str(&text, "far.toml").unwrap();
    let tuning = StepTuning::default();
    let p = planner(&model, &world, &tuning);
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
