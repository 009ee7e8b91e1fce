//! Values that parse but make no physical sense are refused at load, with the
//! file, the field, the value and the bound.
use inchworm_kinematics::bounds::{check_home, BASE_NAME_BYTES};
use inchworm_kinematics::{ArmModel, World};

const ARM: &str = include_str!("../../config/arms/default.toml");
const WORLD: &str = include_str!("../../config/worlds/default.toml");

fn arm_error(from: &str, to: &str) -> String {
    let text = ARM.replacen(from, to, 1);
    assert_ne!(text, ARM, "{from} is in the default arm");
    let e = ArmModel::from_toml_str(&text, "arm.toml").expect_err(to);
    e.to_string()
}

fn world_error(text: &str) -> String {
    World::from_toml_str(text, "world.toml")
        .expect_err(text)
        .to_string()
}

#[test]
fn a_link_of_1e300_m_is_refused_with_the_bound() {
    let e = arm_error("d = 0.06", "d = 1e300");
    eprintln!("{e}");
    assert!(e.starts_with("arm.toml: field `joint["), "{e}");
    assert!(e.contains(".d` = 1e300 m"), "{e}");
    assert!(e.contains("<= 10 m"), "{e}");
}

#[test]
fn a_joint_speed_of_1e30_is_refused_with_the_bound() {
    let e = arm_error("max_velocity = 1.0", "max_velocity = 1e30");
    eprintln!("{e}");
    assert!(e.contains("max_velocity` = 1e30 rad/s"), "{e}");
    assert!(e.contains("<= 10 rad/s"), "{e}");
}

#[test]
fn a_capture_envelope_of_100_m_is_refused() {
    let e = world_error(&WORLD.replace("position_tolerance = 0.005", "position_tolerance = 100"));
    eprintln!("{e}");
    assert_eq!(
        e,
        "world.toml: field `envelope.position_tolerance` = 100 m is outside the bound <= 0.05 m"
    );
}

#[test]
fn two_bases_at_the_same_position_are_refused() {
    let e = world_error(&WORLD.replace("[0.40, 0.0, 0.30]", "[0.0, 0.0, 0.0]"));
    eprintln!("{e}");
    assert!(
        e.contains("base[2].position` = 0.0000 m from base `floor`"),
        "{e}"
    );
    assert!(e.contains("> 0.0100 m apart"), "{e}");
}

#[test]
fn an_over_long_base_name_is_refused_at_load_with_the_limit() {
    let long = "b".repeat(BASE_NAME_BYTES + 1);
    let e = world_error(&WORLD.replace("name = \"wall\"", &format!("name = \"{long}\"")));
    eprintln!("{e}");
    assert!(e.contains("base[2].name"), "{e}");
    assert!(e.contains("(33 bytes)"), "{e}");
    assert!(e.contains("at most 32 bytes"), "{e}");
    // Exactly the limit loads.
    let fits = "b".repeat(BASE_NAME_BYTES);
    World::from_toml_str(
        &WORLD.replace("name = \"wall\"", &format!("name = \"{fits}\"")),
        "w",
    )
    .unwrap();
}

#[test]
fn a_home_outside_the_arms_limits_is_refused_naming_both() {
    let world = World::from_toml_str(
        &WORLD.replace("home = [0.0, 0.3, 0.6,", "home = [0.0, 0.3, 6.0,"),
        "world.toml",
    )
    .unwrap();
    let arm = ArmModel::preset("default").unwrap();
    let e = check_home(&world, &arm).unwrap_err().to_string();
    eprintln!("{e}");
    assert_eq!(
        e,
        "world `default`: home joint 3 = 6 rad is outside arm `default`'s limits -4.71..4.71 rad"
    );
    check_home(&World::preset("default").unwrap(), &arm).unwrap();
}

#[test]
fn the_presets_are_inside_every_bound() {
    for arm in ArmModel::preset_names() {
        ArmModel::preset(arm).unwrap();
    }
    World::preset("default").unwrap();
}

#[test]
fn an_ik_target_of_1e300_m_is_out_of_reach_not_singular() {
    use inchworm_kinematics::{solve_closed_form, ArmEnd, Chain, IkError, LockedJoint, Pose};
    let arm = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&arm, ArmEnd::End0);
    let target = Pose::translation(1e300, 0.0, 0.0);
    let e = solve_closed_form(&chain, &arm.limits, &target, LockedJoint::Base(0.0)).unwrap_err();
    let IkError::BeyondReach { distance, reach } = e else {
        panic!("expected out of reach, got {e}");
    };
    assert_eq!(distance, 1e300);
    // Links end to end bound the span from above.
    assert!(reach >= arm.span() && reach < 2.0, "{reach}");
    let text = e.to_string();
    eprintln!("{text}");
    assert!(
        text.contains("would be 1e300 m from the base end, the arm reaches at most 0."),
        "{text}"
    );
}

#[test]
fn a_brake_torque_is_optional_positive_and_bounded() {
    use inchworm_kinematics::{ArmModel, FileError, ModelError};
    let model = ArmModel::preset("default").unwrap();
    assert!(model
        .brake_torques_nm
        .iter()
        .all(|t| *t == inchworm_kinematics::model::DEFAULT_BRAKE_TORQUE_NM));
    let base = include_str!("../../config/arms/default.toml");
    let given = base.replacen("radius = 0.02", "radius = 0.02\nbrake_torque = 7.5", 1);
    let model = ArmModel::from_toml_str(&given, "arm.toml").unwrap();
    assert_eq!(model.brake_torques_nm[0], 7.5);
    assert_eq!(model.brake_torques_nm[1], 20.0);
    for bad in ["0.0", "-3.0", "1e9", "nan"] {
        let text = base.replacen(
            "radius = 0.02",
            &format!("radius = 0.02\nbrake_torque = {bad}"),
            1,
        );
        match ArmModel::from_toml_str(&text, "arm.toml").unwrap_err() {
            ModelError::File(FileError::InvalidField {
                source_name, field, ..
            }) => {
                assert_eq!(source_name, "arm.toml");
                assert_eq!(field, "joint[1].brake_torque");
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
}
