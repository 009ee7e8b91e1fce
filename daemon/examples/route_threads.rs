//! Route search on one thread (the baseline) against every core, in one run:
//! the module world's route from the start to `floor-c`, searched twice each
//! way, alternating. Prints each search's wall time, plans tried and steps,
//! the ratio, and whether both found the same route (they must).
//!
//! `cargo run --release -p inchworm-daemon --example route_threads -- [TARGET]`
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::Planner;
use inchworm_planner::tuning::StepTuning;

fn main() {
    let target_name = std::env::args().nth(1).unwrap_or_else(|| "floor-c".into());
    let model = ArmModel::preset("default").expect("default arm");
    let world = World::preset("module").expect("module world");
    let tuning = StepTuning::default();
    let planner = Planner {
        model: &model,
        world: &world,
        tuning: &tuning,
        dt: 1e-3,
    };
    let target = world
        .base_index(&target_name)
        .expect("a base of the module world");
    let start = Stance::initial(&world);
    let q = JointVector::from_column_slice(&world.home);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut seconds = [Vec::new(), Vec::new()];
    let mut routes = [None, None];
    for round in 0..2 {
        for (k, threads) in [1, cores].into_iter().enumerate() {
            let route = planner
                .route_on_threads(start, q, target, threads)
                .expect("a route to the target");
            println!(
                "round {round}, {threads} thread(s): {:.1} s, {} plans, {} steps",
                route.search_s,
                route.plans_tried,
                route.steps.len()
            );
            seconds[k].push(route.search_s);
            routes[k] = Some(route.bases());
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "route to `{target_name}`: 1 thread [B] {:.1} s, {cores} threads {:.1} s, ratio {:.2}; same route: {}",
        mean(&seconds[0]),
        mean(&seconds[1]),
        mean(&seconds[1]) / mean(&seconds[0]),
        routes[0] == routes[1]
    );
}
