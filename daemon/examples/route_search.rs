//! The module route, searched as `armctl route` searches it: from the start to
//! `floor-c` (or TARGET), then back to `floor-a` from where that route ends,
//! ROUNDS times (default 3). Prints each search's wall time, full step plans
//! and route, then the median per direction. The figures before the route
//! search over postures come from `route_threads` of commit fe8d7a3 run in the
//! same session (see the README's "Routes" figures for the commands).
//!
//! `cargo run --release -p inchworm-daemon --example route_search -- [TARGET] [ROUNDS]`
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::route::Route;
use inchworm_planner::stance::Stance;
use inchworm_planner::testing;

fn main() {
    let mut args = std::env::args().skip(1);
    let there = args.next().unwrap_or_else(|| "floor-c".into());
    let rounds: usize = args
        .next()
        .map_or(3, |r| r.parse().expect("ROUNDS is a count"));
    let model = ArmModel::preset("default").expect("default arm");
    let world = World::preset("module").expect("module world");
    let planner = testing::planner(&model, &world);
    let name = |b: usize| world.bases[b].name.as_str();
    let there = world
        .base_index(&there)
        .expect("a base of the module world");
    let back = 0;
    let start = Stance::initial(&world);
    let q = JointVector::from_column_slice(&world.home);
    let show = |what: &str, round: usize, r: &Route| {
        let bases: Vec<&str> = r.bases().into_iter().map(name).collect();
        let motion: f64 = r.steps.iter().map(|s| s.motion_duration()).sum();
        println!(
            "round {round}, {what}: {:.3} s, {} full step plans, {} steps ({}), {motion:.1} s of motion",
            r.search_s,
            r.step_plans,
            r.steps.len(),
            bases.join(" -> ")
        );
    };
    let mut seconds = [Vec::new(), Vec::new()];
    let mut plans = [0, 0];
    for round in 0..rounds {
        let out = planner.route(start, q, there).expect("a route there");
        show(
            &format!("{} -> {}", name(start.support_base), name(there)),
            round,
            &out,
        );
        let end = out.steps.last().expect("the start is not the target");
        let home = planner
            .route(end.after, end.latch_q, back)
            .expect("a route back");
        show(&format!("{} -> {}", name(there), name(back)), round, &home);
        for (k, r) in [out, home].iter().enumerate() {
            seconds[k].push(r.search_s);
            plans[k] = r.step_plans;
        }
    }
    for (k, what) in ["there", "back"].iter().enumerate() {
        let v = &mut seconds[k];
        v.sort_by(f64::total_cmp);
        println!(
            "route {what}: search p50 {:.3} s (min {:.3}, max {:.3}) over {rounds} rounds, {} full step plans",
            v[v.len() / 2],
            v[0],
            v[v.len() - 1],
            plans[k]
        );
    }
}
