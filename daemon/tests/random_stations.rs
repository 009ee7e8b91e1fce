//! Property test over seeded random stations (`common/random_station.rs`):
//! from the start, the arm takes up to three steps, each time to the first
//! base (in a seeded order) the planner accepts. Every step the planner
//! refuses is refused before any motion, with a reason; every step it
//! accepts is walked on the kinematic backend in-process and succeeds, with
//! the joint limits kept and the solids cleared on every tick (measured by
//! `common/tick_clearance.rs`, not by the planner's check), and ends in a
//! stance from which the end that swings next can back away.
//!
//! `INCHWORM_STATIONS=N` (default 3) sets how many stations, from seed 0.
mod common;
use common::random_station::random_station;
use common::walker::Walker;
use inchworm_kinematics::ArmModel;
use inchworm_protocol::OutcomeCode;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const STEPS: usize = 3;

#[test]
fn accepted_steps_are_walked_clear_and_refusals_come_before_motion() {
    let stations: u64 = std::env::var("INCHWORM_STATIONS")
        .ok()
        .map_or(3, |v| v.parse().expect("INCHWORM_STATIONS is a count"));
    let model = ArmModel::preset("default").unwrap();
    let (mut accepted, mut refused) = (0, 0);
    let mut least = (f64::INFINITY, String::new());
    for seed in 0..stations {
        let (text, world) = random_station(seed, &model);
        let mut w = Walker::on(model.clone(), world.clone());
        w.check_clearance_every_tick();
        let mut order = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        'steps: for _ in 0..STEPS {
            let stance = w.machine.stance();
            let mut targets: Vec<usize> = (0..world.bases.len())
                .filter(|&b| b != stance.support_base && Some(b) != stance.swing_base)
                .collect();
            targets.shuffle(&mut order);
            for target in targets {
                let (tick, q) = (w.tick, w.machine.setpoint().q);
                match w.walk(&[target]) {
                    Err(reason) => {
                        refused += 1;
                        assert_eq!(w.tick, tick, "station {seed}: refused after motion");
                        assert_eq!(w.machine.setpoint().q, q, "station {seed}: moved");
                        assert!(!reason.to_string().is_empty());
                    }
                    Ok(end) => {
                        accepted += 1;
                        assert_eq!(
                            end.outcome,
                            OutcomeCode::Succeeded,
                            "station {seed}, step onto {}: {}\n{text}",
                            world.bases[target].name,
                            end.abort.reason
                        );
                        assert!(
                            w.can_back_away(),
                            "station {seed}: stranded on {}\n{text}",
                            world.bases[target].name
                        );
                        continue 'steps;
                    }
                }
            }
            break;
        }
        if w.least_clearance.0 < least.0 {
            least = w.least_clearance.clone();
        }
    }
    println!(
        "{stations} stations: {accepted} steps accepted and walked, {refused} refused before motion; \
         least clearance on any tick {:.4} m ({})",
        least.0, least.1
    );
    assert!(accepted > 0, "no step was accepted on any station");
}
