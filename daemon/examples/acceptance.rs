//! Acceptance benchmark over two sets of seeded stations, walked by planning
//! only: from the start, each step goes to a base neither end holds (the next
//! in order), up to 6 steps, until the planner refuses one. Prints, per set,
//! the acceptance rate of the steps tried, how many stations were walked all
//! 6 steps, the plan time per step (p50, p99, max) of this build, the time
//! to a refusal (p50, p99), and, with `--oracle`, how many refused steps the
//! oracle (the same search with a budget of about 30 s a step: 100 000
//! iterations, every goal's straight edge, every reached goal's approach) finds possible, so acceptance
//! is also given against the steps possible per the oracle. Then the demo
//! walk's (floor, wall, ceiling on the default station) total motion time.
//!
//! - `perturbed`: the default station's three bases moved by up to 6 cm and
//!   tilted by up to 20°, plus a fourth base at a random place and axis,
//!   reachable or not; no solids but the plates, so this set also runs on
//!   builds from before the world had solids (to compare with them).
//! - `rooms`: the property test's random stations (`tests/common/random_station.rs`:
//!   a room's slabs as solids, 4 to 7 tilted bases on its surfaces).
//!
//! `cargo run --release -p inchworm-daemon --example acceptance -- [STATIONS] [SEED] [--reasons] [--oracle]`
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::Planner;
use inchworm_planner::testing;
use inchworm_planner::tuning::StepTuning;
use std::time::Instant;

#[path = "../tests/common/random_station.rs"]
mod random_station;

/// splitmix64: a small seeded generator, so every run sees the same stations.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn within(&mut self, half: f64) -> f64 {
        (2.0 * self.next() - 1.0) * half
    }
}

fn station(rng: &mut Rng) -> String {
    let bases = [
        ("floor", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("wall", [0.40, 0.0, 0.30], [-1.0, 0.0, 0.0]),
        ("ceiling", [0.15, 0.0, 0.60], [0.0, 0.0, -1.0]),
    ];
    let mut text = String::from(
        "start_roll = 0.0\nhome = [0.0, 0.3, 0.6, -1.2, 0.6, 0.3, 0.0]\n\
         [envelope]\nposition_tolerance = 0.005\nangle_tolerance = 0.05\n",
    );
    let tilt = 20f64.to_radians().tan();
    for (i, (name, p, a)) in bases.iter().enumerate() {
        // The first base stays put so that the home pose stays clear of it.
        let (dp, da) = if i == 0 { (0.0, 0.0) } else { (0.06, tilt) };
        text += &format!(
            "[[base]]\nname = \"{name}\"\nposition = [{}, {}, {}]\naxis = [{}, {}, {}]\n",
            p[0] + rng.within(dp),
            p[1] + rng.within(dp),
            p[2] + rng.within(dp),
            a[0] + rng.within(da),
            a[1] + rng.within(da),
            a[2] + rng.within(da),
        );
    }
    text += &format!(
        "[[base]]\nname = \"extra\"\nposition = [{}, {}, {}]\naxis = [{}, {}, {}]\n",
        rng.within(0.6),
        rng.within(0.6),
        0.3 + rng.within(0.4),
        rng.within(1.0),
        rng.within(1.0),
        rng.within(1.0) + 0.01,
    );
    text
}

fn main() {
    let mut args = std::env::args().skip(1);
    let stations: usize = args.next().map_or(40, |a| a.parse().expect("STATIONS"));
    let seed: u64 = args.next().map_or(11, |a| a.parse().expect("SEED"));
    let flags: Vec<String> = args.collect();
    let verbose = flags.iter().any(|a| a == "--reasons");
    let oracle = flags.iter().any(|a| a == "--oracle");
    let model = ArmModel::preset("default").unwrap();
    let mut rng = Rng(seed);
    let perturbed: Vec<World> = (0..stations)
        .map(|_| World::from_toml_str(&station(&mut rng), "random.toml").unwrap())
        .collect();
    report(
        "perturbed",
        seed,
        &walk_all(&model, &perturbed, verbose, oracle),
    );
    let rooms: Vec<World> = (0..stations as u64)
        .map(|k| random_station::random_station(seed.wrapping_add(k), &model).1)
        .collect();
    report("rooms", seed, &walk_all(&model, &rooms, verbose, oracle));
    let world = World::preset("default").unwrap();
    let planner = testing::planner(&model, &world);
    let targets = [1, 2];
    let walk = planner
        .plan_walk(
            Stance::initial(&world),
            JointVector::from_column_slice(&world.home),
            &targets,
        )
        .expect("the demo walk is planned");
    let steps: Vec<f64> = (0..walk.len())
        .map(|i| walk.step(i).unwrap().motion_duration())
        .collect();
    println!(
        "demo walk (floor, wall, ceiling): motion time {:.2} s (steps {:?} s)",
        steps.iter().sum::<f64>(),
        steps
            .iter()
            .map(|s| (s * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
}

/// The oracle's tuning: the planner's search with a budget of about 30 s
/// a step (`None` on a build without the search).
fn oracle_tuning() -> Option<StepTuning> {
    Some(StepTuning {
        transfer_iterations: 100_000,
        direct_goals: usize::MAX,
        goal_tries: usize::MAX,
        ..StepTuning::default()
    })
}

/// Steps tried, accepted, stations walked all 6 steps, plan times (ms),
/// refusal times (ms), refused steps the oracle was asked about and found possible.
struct Tally {
    stations: usize,
    tried: usize,
    accepted: usize,
    walked_through: usize,
    times: Vec<f64>,
    refusal_times: Vec<f64>,
    oracle_asked: usize,
    oracle_possible: usize,
}

fn walk_all(model: &ArmModel, worlds: &[World], verbose: bool, oracle: bool) -> Tally {
    let oracle = oracle.then(oracle_tuning).flatten();
    let mut tally = Tally {
        stations: worlds.len(),
        tried: 0,
        accepted: 0,
        walked_through: 0,
        times: Vec::new(),
        refusal_times: Vec::new(),
        oracle_asked: 0,
        oracle_possible: 0,
    };
    for world in worlds {
        let planner = testing::planner(model, world);
        let mut stance = Stance::initial(world);
        let mut q = JointVector::from_column_slice(&world.home);
        let mut steps = 0;
        for _ in 0..6 {
            let held = [Some(stance.support_base), stance.swing_base];
            let Some(target) = (0..world.bases.len())
                .map(|k| (stance.support_base + 1 + k) % world.bases.len())
                .find(|b| !held.contains(&Some(*b)))
            else {
                break;
            };
            tally.tried += 1;
            let start = Instant::now();
            let plan = planner.plan_step(stance, q, target);
            let ms = start.elapsed().as_secs_f64() * 1e3;
            tally.times.push(ms);
            if plan.is_err() {
                tally.refusal_times.push(ms);
            }
            match plan {
                Ok(step) => {
                    tally.accepted += 1;
                    steps += 1;
                    stance = step.after;
                    q = step.latch_q;
                }
                Err(e) => {
                    if verbose {
                        println!("refused: {e}");
                    }
                    if let Some(oracle) = &oracle {
                        let slow = Planner {
                            tuning: oracle,
                            ..planner
                        };
                        tally.oracle_asked += 1;
                        let found = slow.plan_step(stance, q, target).is_ok();
                        tally.oracle_possible += usize::from(found);
                        if verbose && found {
                            println!("  ... possible per the oracle");
                        }
                    }
                    break;
                }
            }
        }
        if steps == 6 {
            tally.walked_through += 1;
        }
    }
    tally
}

/// The `p` quantile of `v` (nearest rank), NaN when empty.
fn quantile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn report(set: &str, seed: u64, t: &Tally) {
    println!(
        "{set}: {} stations (seed {seed}): {}/{} steps accepted ({:.1} %), \
         {} stations walked 6 steps; plan time per step p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; \
         refusal time p50 {:.2} ms, p99 {:.2} ms ({} refusals)",
        t.stations,
        t.accepted,
        t.tried,
        100.0 * t.accepted as f64 / t.tried.max(1) as f64,
        t.walked_through,
        quantile(&t.times, 0.5),
        quantile(&t.times, 0.99),
        quantile(&t.times, 1.0),
        quantile(&t.refusal_times, 0.5),
        quantile(&t.refusal_times, 0.99),
        t.refusal_times.len(),
    );
    if t.oracle_asked > 0 {
        let possible = t.accepted + t.oracle_possible;
        println!(
            "{set}: oracle: {} of {} refused steps possible; accepted / possible per the oracle {}/{} ({:.1} %)",
            t.oracle_possible,
            t.oracle_asked,
            t.accepted,
            possible,
            100.0 * t.accepted as f64 / possible.max(1) as f64
        );
    }
}
