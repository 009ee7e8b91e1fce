//! A row of floor bases 0.40 m apart (plates only) walked on the kinematic
//! backend to its end, every step but the first swinging the free end over
//! the support, with the joint limits and the solids checked on every tick;
//! then the same row walked back from its far end (the world mirrored: a
//! pure row gives the trailing end no base to turn round on).
mod common;
use common::walker::Walker;
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::OutcomeCode;

fn row(positions: &[f64]) -> World {
    let mut text = String::from(
        "start_roll = 0.0\nhome = [0.0, 0.3, 0.6, -1.2, 0.6, 0.3, 0.0]\n\
         [envelope]\nposition_tolerance = 0.005\nangle_tolerance = 0.05\n",
    );
    for (i, x) in positions.iter().enumerate() {
        text += &format!(
            "[[base]]\nname = \"f{}\"\nposition = [{x}, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n",
            i + 1
        );
    }
    World::from_toml_str(&text, "row.toml").unwrap()
}

fn walk_row(world: World) {
    let targets: Vec<usize> = (1..world.bases.len()).collect();
    let mut w = Walker::on(ArmModel::preset("default").unwrap(), world);
    w.check_clearance_every_tick();
    let end = w.walk(&targets).expect("the row is planned");
    assert_eq!(end.outcome, OutcomeCode::Succeeded, "{}", end.abort.reason);
    let stance = w.machine.stance();
    assert_eq!(stance.support_base, targets.len());
    assert!(w.can_back_away());
    println!(
        "walked {} steps; least clearance on any tick {:.4} m ({})",
        targets.len(),
        w.least_clearance.0,
        w.least_clearance.1
    );
}

#[test]
fn a_row_of_floor_bases_is_walked_to_its_end_and_back() {
    walk_row(row(&[0.0, 0.4, 0.8, 1.2]));
    walk_row(row(&[1.2, 0.8, 0.4, 0.0]));
}
