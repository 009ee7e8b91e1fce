//! The transfer search through `Planner::plan_step`: the row of floor bases,
//! repeatability, and each refusal's cause.
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::PlanError;
use inchworm_planner::testing;
use inchworm_planner::tuning::StepTuning;

const HOME: &str = "home = [0.0, 0.3, 0.6, -1.2, 0.6, 0.3, 0.0]";

/// Floor bases `spacing` apart along x, plates only, `extra` appended.
fn row(count: usize, spacing: f64, extra: &str) -> World {
    let mut text = format!(
        "start_roll = 0.0\n{HOME}\n[envelope]\nposition_tolerance = 0.005\nangle_tolerance = 0.05\n"
    );
    for i in 0..count {
        text += &format!(
            "[[base]]\nname = \"f{}\"\nposition = [{}, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n",
            i + 1,
            spacing * i as f64
        );
    }
    World::from_toml_str(&(text + extra), "row.toml").unwrap()
}

fn start(world: &World) -> (Stance, JointVector) {
    (
        Stance::initial(world),
        JointVector::from_column_slice(&world.home),
    )
}

#[test]
fn the_row_of_floor_bases_is_planned_to_its_end_each_step_swinging_over_the_support() {
    let model = ArmModel::preset("default").unwrap();
    let world = row(5, 0.40, "");
    let tuning = StepTuning::default();
    let p = testing::tuned(&model, &world, &tuning);
    let (stance, q) = start(&world);
    let walk = p.plan_walk(stance, q, &[1, 2, 3, 4]).unwrap();
    assert_eq!(walk.len(), 4);
    let last = walk.last().unwrap();
    assert_eq!(last.after.support_base, 4);
    assert_eq!(last.after.swing_base, Some(3));
    for i in 0..walk.len() {
        let step = walk.step(i).unwrap();
        assert!(step.clearance.least().distance >= tuning.clearance_margin);
        assert!(step.transfer.duration() > 0.0);
    }
}

#[test]
fn the_same_request_from_the_same_state_gives_the_same_plan() {
    let model = ArmModel::preset("default").unwrap();
    let world = row(3, 0.40, "");
    let tuning = StepTuning::default();
    let p = testing::tuned(&model, &world, &tuning);
    let (stance, q) = start(&world);
    let first = p.plan_step(stance, q, 1).unwrap();
    let second_step =
        |s: &inchworm_planner::step_plan::StepPlan| p.plan_step(s.after, s.latch_q, 2).unwrap();
    assert_eq!(p.plan_step(stance, q, 1).unwrap(), first);
    assert_eq!(second_step(&first), second_step(&first));
}

#[test]
fn a_lid_over_the_target_refuses_every_goal_naming_the_lid() {
    let model = ArmModel::preset("default").unwrap();
    let lid = "[[solid]]\nname = \"lid\"\ncenter = [0.4, 0.0, 0.075]\nhalf_extents = [0.12, 0.12, 0.01]\n";
    let world = row(2, 0.40, lid);
    let tuning = StepTuning::default();
    let p = testing::tuned(&model, &world, &tuning);
    let (stance, q) = start(&world);
    match p.plan_step(stance, q, 1) {
        Err(PlanError::GoalsBlocked {
            base,
            goals,
            obstacle,
            ..
        }) => {
            assert_eq!(base, "f2");
            assert!(goals > 10, "{goals}");
            assert_eq!(obstacle, "solid `lid`");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_search_without_budget_names_its_budget() {
    let model = ArmModel::preset("default").unwrap();
    let world = row(3, 0.40, "");
    let tuning = StepTuning {
        transfer_iterations: 0,
        direct_goals: 0,
        ..StepTuning::default()
    };
    let p = testing::tuned(&model, &world, &tuning);
    let (stance, q) = start(&world);
    let e = p.plan_step(stance, q, 1).unwrap_err();
    assert!(
        matches!(e, PlanError::NoTransferPath { iterations: 0, goals, .. } if goals > 0),
        "{e:?}"
    );
    assert!(e.to_string().contains("0 iterations"), "{e}");
}
