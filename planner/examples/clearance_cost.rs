//! Cost of one configuration's clearance check, the sphere check against
//! parry3d's exact check, same run, same configurations (random joints on
//! the default and module stations, chain rooted at end 0 on the first
//! base). Prints ns per configuration (p50 over 15 rounds) and the ratio.
//!
//! `cargo run --release -p inchworm-planner --example clearance_cost`
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, CollisionModel, JointVector, World};
use inchworm_planner::clearance::edge::sample_keep;
use inchworm_planner::clearance::{SphereCheck, BATCH};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let model = ArmModel::preset("default").unwrap();
    let mut seed = 0x1234_5678_u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for name in ["default", "module"] {
        let world = World::preset(name).unwrap();
        let exact = CollisionModel::new(&model, &world, 0.02);
        let chain = Chain::new(&model, ArmEnd::End0);
        let root = world.bases[0].frame(0.0);
        let fast = SphereCheck::new(&exact, &world, chain, &root, sample_keep(0.01, 0.01));
        let qs: Vec<JointVector> = (0..4000)
            .map(|_| {
                JointVector::from_fn(|j, _| {
                    let l = &model.limits[j];
                    l.min + (l.max - l.min) * next()
                })
            })
            .collect();
        let clear = qs.iter().filter(|q| fast.check(q).is_ok()).count();
        let (mut f1, mut f4, mut p) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..15 {
            let t = Instant::now();
            for q in &qs {
                black_box(fast.check(black_box(q)).is_ok());
            }
            f1.push(t.elapsed().as_nanos() as f64 / qs.len() as f64);
            let t = Instant::now();
            for batch in qs.chunks(BATCH) {
                black_box(fast.first_contact(black_box(batch)));
            }
            f4.push(t.elapsed().as_nanos() as f64 / qs.len() as f64);
            let t = Instant::now();
            for q in &qs {
                black_box(exact.clearance(&chain, &root, black_box(q)).distance);
            }
            p.push(t.elapsed().as_nanos() as f64 / qs.len() as f64);
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (f1, f4, p) = (median(&mut f1), median(&mut f4), median(&mut p));
        println!(
            "{name:8} {} solids, {clear}/{} clear: spheres {f1:.0} ns/config one at a time, {f4:.0} ns/config {BATCH} at a time; parry3d {p:.0} ns/config; parry/spheres {:.1}x",
            world.solids.len(),
            qs.len(),
            p / f4.min(f1)
        );
    }
}
