//! Acceptance benchmark over two sets of seeded stations, walked by planning
//! only: from the start, each step goes to a base neither end holds (the next
//! in order), up to 6 steps, until the planner refuses one. Prints, per set,
//! the acceptance rate of the steps tried, how many stations were walked all
//! 6 steps, and the plan time per step (p50, p99) of this build.
//!
//! - `perturbed`: the default station's three bases moved by up to 6 cm and
//!   tilted by up to 20°, plus a fourth base at a random place and axis,
//!   reachable or not; no solids but the plates, so this set also runs on
//!   builds from before the world had solids (to compare with them).
//! - `rooms`: the property test's random stations (`tests/common/random_station.rs`:
//!   a room's slabs as solids, 4 to 7 tilted bases on its surfaces).
//!
//! `cargo run --release -p inchworm-daemon --example acceptance -- [STATIONS] [SEED] [--reasons]`
use inchworm_kinematics::{ArmModel, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::Planner;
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
    let verbose = args.next().is_some_and(|a| a == "--reasons");
    let model = ArmModel::preset("default").unwrap();
    let mut rng = Rng(seed);
    let perturbed: Vec<World> = (0..stations)
        .map(|_| World::from_toml_str(&station(&mut rng), "random.toml").unwrap())
        .collect();
    report("perturbed", seed, &walk_all(&model, &perturbed, verbose));
    let rooms: Vec<World> = (0..stations as u64)
        .map(|k| random_station::random_station(seed.wrapping_add(k), &model).1)
        .collect();
    report("rooms", seed, &walk_all(&model, &rooms, verbose));
}

/// Steps tried, accepted, stations walked all 6 steps, plan times (ms).
struct Tally {
    stations: usize,
    tried: usize,
    accepted: usize,
    walked_through: usize,
    times: Vec<f64>,
}

fn walk_all(model: &ArmModel, worlds: &[World], verbose: bool) -> Tally {
    let tuning = StepTuning::default();
    let mut tally = Tally {
        stations: worlds.len(),
        tried: 0,
        accepted: 0,
        walked_through: 0,
        times: Vec::new(),
    };
    for world in worlds {
        let planner = Planner {
            model,
            world,
            tuning: &tuning,
            dt: 1e-3,
        };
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
            tally.times.push(start.elapsed().as_secs_f64() * 1e3);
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

fn report(set: &str, seed: u64, t: &Tally) {
    let mut times = t.times.clone();
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    println!(
        "{set}: {} stations (seed {seed}): {}/{} steps accepted ({:.1} %), \
         {} stations walked 6 steps; plan time per step p50 {:.1} ms, p99 {:.1} ms",
        t.stations,
        t.accepted,
        t.tried,
        100.0 * t.accepted as f64 / t.tried.max(1) as f64,
        t.walked_through,
        pct(0.5),
        pct(0.99)
    );
}
