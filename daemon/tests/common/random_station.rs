//! Seeded random stations: a box-shaped room of random size around the
//! first base (the arm's start, on the floor at the origin), its floor,
//! ceiling and four walls as solids, and 4 to 7 more bases on those
//! surfaces at random places, each tilted off its surface by up to 30° on a
//! short pedestal (so most are not axis-aligned), some in reach and some not.
//! The same seed always gives the same station.
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, CollisionModel, JointVector, World};
use inchworm_planner::tuning::StepTuning;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write;

/// The default world's home pose: end 1 folded up over the first base.
const HOME: [f64; 7] = [0.0, 0.3, 0.6, -1.2, 0.6, 0.3, 0.0];
/// Thickness of the room's slabs (m).
const SLAB: f64 = 0.05;
/// How far a tilted base stands off its surface (m).
const PEDESTAL: f64 = 0.03;

/// The station of `seed` for `model`, as TOML (the world file a user would
/// write) and loaded. Rooms whose start pose does not keep the planner's
/// margin are drawn again, so every station is one the arm can start in.
pub fn random_station(seed: u64, model: &ArmModel) -> (String, World) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    loop {
        let text = draw(&mut rng);
        let world = World::from_toml_str(&text, &format!("random station {seed}"))
            .expect("a drawn station is a valid world");
        let tuning = StepTuning::default();
        let start = CollisionModel::new(model, &world, tuning.face_standoff).clearance(
            &Chain::new(model, ArmEnd::End0),
            &world.bases[0].frame(world.start_roll),
            &JointVector::from_column_slice(&HOME),
        );
        if start.distance >= tuning.clearance_margin {
            return (text, world);
        }
    }
}

fn draw(rng: &mut ChaCha8Rng) -> String {
    // Room: x in [-x0, x1], y in [-y0, y1], z in [0, h] (inner faces).
    let (x0, x1) = (rng.random_range(0.25..0.6), rng.random_range(0.25..0.6));
    let (y0, y1) = (rng.random_range(0.25..0.6), rng.random_range(0.25..0.6));
    let h = rng.random_range(0.5..0.8);
    let mut t = String::new();
    let _ = writeln!(t, "start_roll = 0.0\nhome = {HOME:?}");
    let _ = writeln!(
        t,
        "[envelope]\nposition_tolerance = 0.005\nangle_tolerance = 0.05"
    );
    let _ = writeln!(
        t,
        "[[base]]\nname = \"start\"\nposition = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]"
    );
    let mut placed: Vec<[f64; 3]> = vec![[0.0; 3]];
    let count = rng.random_range(4..=7);
    while placed.len() <= count {
        // Surface: 0 floor, 1 ceiling, 2..6 the walls at -x, +x, -y, +y.
        let surface = rng.random_range(0..6);
        let (mut p, normal): ([f64; 3], [f64; 3]) = match surface {
            0 => (
                [rng.random_range(-x0..x1), rng.random_range(-y0..y1), 0.0],
                [0.0, 0.0, 1.0],
            ),
            1 => (
                [rng.random_range(-x0..x1), rng.random_range(-y0..y1), h],
                [0.0, 0.0, -1.0],
            ),
            2 => (
                [
                    -x0,
                    rng.random_range(-y0..y1),
                    rng.random_range(0.1..h - 0.1),
                ],
                [1.0, 0.0, 0.0],
            ),
            3 => (
                [
                    x1,
                    rng.random_range(-y0..y1),
                    rng.random_range(0.1..h - 0.1),
                ],
                [-1.0, 0.0, 0.0],
            ),
            4 => (
                [
                    rng.random_range(-x0..x1),
                    -y0,
                    rng.random_range(0.1..h - 0.1),
                ],
                [0.0, 1.0, 0.0],
            ),
            _ => (
                [
                    rng.random_range(-x0..x1),
                    y1,
                    rng.random_range(0.1..h - 0.1),
                ],
                [0.0, -1.0, 0.0],
            ),
        };
        // Tilted by up to 30 degrees (tan 30 = 0.577) in a random direction.
        let tilt: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.577..0.577));
        let axis: [f64; 3] = std::array::from_fn(|i| normal[i] + tilt[i] * (1.0 - normal[i].abs()));
        for i in 0..3 {
            p[i] += normal[i] * PEDESTAL;
        }
        if placed
            .iter()
            .any(|q| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>() < 0.15f64.powi(2))
        {
            continue;
        }
        let _ = writeln!(
            t,
            "[[base]]\nname = \"b{}\"\nposition = {p:?}\naxis = {axis:?}",
            placed.len()
        );
        placed.push(p);
    }
    // The room's slabs, just behind its inner faces.
    let (cx, cy) = (0.5 * (x1 - x0), 0.5 * (y1 - y0));
    let (hx, hy, hz) = (
        0.5 * (x0 + x1) + SLAB,
        0.5 * (y0 + y1) + SLAB,
        0.5 * h + SLAB,
    );
    let slabs = [
        ("floor", [cx, cy, -0.5 * SLAB - 0.01], [hx, hy, 0.5 * SLAB]),
        (
            "ceiling",
            [cx, cy, h + 0.5 * SLAB + 0.01],
            [hx, hy, 0.5 * SLAB],
        ),
        (
            "wall -x",
            [-x0 - 0.5 * SLAB - 0.01, cy, 0.5 * h],
            [0.5 * SLAB, hy, hz],
        ),
        (
            "wall +x",
            [x1 + 0.5 * SLAB + 0.01, cy, 0.5 * h],
            [0.5 * SLAB, hy, hz],
        ),
        (
            "wall -y",
            [cx, -y0 - 0.5 * SLAB - 0.01, 0.5 * h],
            [hx, 0.5 * SLAB, hz],
        ),
        (
            "wall +y",
            [cx, y1 + 0.5 * SLAB + 0.01, 0.5 * h],
            [hx, 0.5 * SLAB, hz],
        ),
    ];
    for (name, c, e) in slabs {
        let _ = writeln!(
            t,
            "[[solid]]\nname = \"{name}\"\ncenter = {c:?}\nhalf_extents = {e:?}"
        );
    }
    t
}
