//! Sequences of steps on one arm that keeps walking, in-process against the
//! kinematic backend: after any accepted step the arm can take another one.
//! Every tick is checked against the joint limits independently of the planner.
mod common;
use common::walker::Walker;
use inchworm_daemon::r#loop::step_machine::GoalEnd;
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, IkError, Pose, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::PlanError;
use inchworm_protocol::OutcomeCode;
use proptest::prelude::*;

fn succeeded(end: Result<GoalEnd, PlanError>, what: &str) {
    match end {
        Ok(e) => assert_eq!(e.outcome, OutcomeCode::Succeeded, "{what}: {:?}", e.abort),
        Err(e) => panic!("{what}: rejected: {e}"),
    }
}

#[test]
fn after_the_demo_walk_the_arm_steps_back_to_the_floor_and_on() {
    let mut w = Walker::new("default", "default");
    let (floor, wall, ceiling) = (w.base("floor"), w.base("wall"), w.base("ceiling"));
    succeeded(w.walk(&[wall, ceiling]), "the demo walk");
    assert!(w.can_back_away(), "stranded after the demo walk");
    succeeded(w.walk(&[floor]), "back to the floor");
    succeeded(w.walk(&[wall]), "then the wall");
    succeeded(w.walk(&[ceiling]), "then the ceiling");
    succeeded(w.walk(&[floor, wall]), "and a walk of two");
}

/// The seed arm (0.5 m links) cannot fold small enough to reach the ceiling
/// from the wall, 0.39 m away: that step is refused before motion with the
/// geometric reason, and the arm goes on walking from where it stands.
/// The seed arm (0.5 m links) cannot fold small enough to reach the ceiling
/// from the wall, 0.39 m away: after its first step that step is refused
/// before motion with the geometric reason, and the arm is not stranded.
#[test]
fn the_seed_arm_steps_and_is_refused_only_what_it_cannot_reach() {
    let mut w = Walker::new("seed", "default");
    let (wall, ceiling) = (w.base("wall"), w.base("ceiling"));
    succeeded(w.walk(&[wall]), "first step");
    assert!(w.can_back_away(), "the seed arm is stranded on the wall");
    match w.walk(&[ceiling]) {
        Err(PlanError::OutOfReach { reason, .. }) => assert!(
            matches!(reason, IkError::WristNearAxis { distance, min_distance } if distance < min_distance),
            "{reason}"
        ),
        other => panic!("the ceiling is closer to the wall than the seed arm folds: {other:?}"),
    }
}

/// One command of a random sequence: a walk to these bases (by index), stopped
/// after this many ticks if given.
#[derive(Debug, Clone)]
struct Command {
    targets: Vec<usize>,
    stop_after: Option<u64>,
}

fn command() -> impl Strategy<Value = Command> {
    (
        prop::collection::vec(0usize..3, 1..=2),
        prop::option::weighted(0.3, 1u64..6000),
    )
        .prop_map(|(targets, stop_after)| Command {
            targets,
            stop_after,
        })
}

impl Walker {
    /// Runs `command`; returns the goal's end, or the planner's refusal.
    fn run(&mut self, command: &Command) -> Result<GoalEnd, PlanError> {
        self.stop_at = command.stop_after.map(|n| self.tick + n);
        let end = self.walk(&command.targets);
        self.stop_at = None;
        end
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5, ..ProptestConfig::default() })]

    /// Random walks on the default station, some stopped part way, some to
    /// bases the arm already holds: every refusal names its reason, every
    /// accepted goal ends once with the per-tick limits kept (checked in
    /// `walk`), and after every goal that succeeded the next legal step is
    /// accepted and the end that swings next can back away from its base.
    #[test]
    fn no_accepted_step_strands_the_arm(commands in prop::collection::vec(command(), 3..6)) {
        let mut w = Walker::new("default", "default");
        let mut last_succeeded = true;
        for command in &commands {
            let stance = w.machine.stance();
            let legal = legal_walk(&command.targets, stance.support_base, stance.swing_base);
            match w.run(command) {
                Ok(end) => {
                    prop_assert!(legal, "an illegal walk was accepted: {:?}", command);
                    last_succeeded = end.outcome == OutcomeCode::Succeeded;
                    if last_succeeded {
                        prop_assert!(w.can_back_away(), "stranded after {:?}", command);
                    } else {
                        prop_assert!(
                            command.stop_after.is_some() && end.abort.cause == inchworm_protocol::AbortCause::StoppedByRequest,
                            "{:?} ended {:?}", command, end
                        );
                    }
                }
                Err(refusal) => {
                    prop_assert!(!refusal.to_string().is_empty());
                    prop_assert!(
                        !(legal && last_succeeded),
                        "a legal walk from a planned stance was refused: {:?}: {}", command, refusal
                    );
                }
            }
        }
    }
}

/// Whether every step of `targets` goes to a base neither end holds at that
/// point of the walk.
fn legal_walk(targets: &[usize], mut support: usize, mut swing: Option<usize>) -> bool {
    for &t in targets {
        if t == support || swing == Some(t) {
            return false;
        }
        (support, swing) = (t, Some(support));
    }
    true
}

/// A post put where the first step's direct transfer sweeps link 4: the step
/// is then planned around it (the transfer search) and walked with every
/// tick clear of it, or refused naming the link and the post.
#[test]
fn a_solid_in_the_transfers_way_is_gone_around_or_named() {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let free = Walker::on(model.clone(), world.clone());
    let wall = free.base("wall");
    let plan = free
        .planner()
        .plan_walk(free.machine.stance(), free.machine.setpoint().q, &[wall])
        .unwrap();
    let step = *plan.step(0).unwrap();
    assert_eq!(
        step.transfer.segment_count(),
        1,
        "the free station needs no detour"
    );
    let middle = step.transfer.eval(0.5 * step.transfer.duration()).q;
    let mut frames = [Pose::identity(); 8];
    Chain::new(&model, ArmEnd::End0).fk_frames(&middle, &mut frames);
    let root = Stance::initial(&world).root_in_world(&world);
    let p = (root * frames[4]).translation.vector;
    let text = format!(
        "{}\n[[solid]]\nname = \"post\"\ncenter = [{}, {}, {}]\nhalf_extents = [0.03, 0.03, 0.03]\n",
        include_str!("../../config/worlds/default.toml"),
        p.x,
        p.y,
        p.z
    );
    let blocked = World::from_toml_str(&text, "post.toml").unwrap();
    let mut w = Walker::on(model.clone(), blocked.clone());
    w.check_clearance_every_tick();
    match w.walk(&[wall]) {
        Ok(end) => {
            assert_eq!(end.outcome, OutcomeCode::Succeeded, "{:?}", end.abort);
            println!("walked around the post");
        }
        Err(e) => {
            let text = e.to_string();
            println!("refused: {text}");
            assert!(text.contains("link ") && text.contains("`post`"), "{text}");
        }
    }
}
