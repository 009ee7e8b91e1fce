//! The sphere check against parry3d's exact distances on random stations.
use super::*;
use inchworm_kinematics::{ArmEnd, ArmModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A station with one base at the origin and `solids` random boxes within
/// reach of the arm.
fn random_world(rng: &mut ChaCha8Rng, solids: usize) -> World {
    let mut text = String::from(
        "start_roll = 0.0\nhome = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n[envelope]\nposition_tolerance = 0.005\nangle_tolerance = 0.05\n[[base]]\nname = \"floor\"\nposition = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n[[base]]\nname = \"far\"\nposition = [0.45, 0.1, 0.2]\naxis = [-1.0, 0.2, 0.1]\n",
    );
    for i in 0..solids {
        let c: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.7..0.7));
        let h: [f64; 3] = std::array::from_fn(|_| rng.random_range(0.01..0.25));
        let a: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        text += &format!(
            "[[solid]]\nname = \"box {i}\"\ncenter = [{}, {}, {}]\nhalf_extents = [{}, {}, {}]\naxis = [{}, {}, {}]\n",
            c[0], c[1], c[2], h[0], h[1], h[2], a[0], a[1], a[2] + 0.01
        );
    }
    World::from_toml_str(&text, "random.toml").unwrap()
}

fn random_q(rng: &mut ChaCha8Rng, model: &ArmModel) -> JointVector {
    JointVector::from_fn(|j, _| rng.random_range(model.limits[j].min..model.limits[j].max))
}

/// The arm standing by end 0 on `world`'s first base at roll 0: parry's
/// exact model (queries bounded at 2 cm), the chain, its root pose, and the
/// sphere check of that chain keeping `keep`.
struct Standing {
    exact: CollisionModel,
    chain: Chain,
    root: Pose,
    fast: SphereCheck,
}

fn standing(model: &ArmModel, world: &World, keep: Keep) -> Standing {
    let exact = CollisionModel::new(model, world, 0.02);
    let chain = Chain::new(model, ArmEnd::End0);
    let root = world.bases[0].frame(0.0);
    let fast = SphereCheck::new(&exact, world, chain, &root, keep);
    Standing {
        exact,
        chain,
        root,
        fast,
    }
}

impl Standing {
    /// Standing on a random world of `bases` bases drawn from `rng`.
    fn on_random_world(rng: &mut ChaCha8Rng, model: &ArmModel, bases: usize, keep: Keep) -> Self {
        standing(model, &random_world(rng, bases), keep)
    }

    /// Parry's distance of the arm at `q` from the solids and between its links.
    fn exact_distance(&self, q: &JointVector) -> f64 {
        self.exact.clearance(&self.chain, &self.root, q).distance
    }
}

/// 1 cm from solids and from the arm's other links.
const KEEP_1_CM: Keep = Keep {
    solid: 0.01,
    link: 0.01,
};

#[test]
fn the_sphere_check_never_clears_what_parry_puts_inside_the_margin() {
    let model = ArmModel::preset("default").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let (mut cleared, mut refused) = (0, 0);
    for station in 0..40 {
        let world = random_world(&mut rng, 1 + station % 4);
        let exact = CollisionModel::new(&model, &world, 0.02);
        for base in [ArmEnd::End0, ArmEnd::End1] {
            let chain = Chain::new(&model, base);
            let root = world.bases[station % 2].frame(rng.random_range(-3.0..3.0));
            for keep in [0.0, 0.01, 0.03] {
                let fast = SphereCheck::new(
                    &exact,
                    &world,
                    chain,
                    &root,
                    Keep {
                        solid: keep,
                        link: keep,
                    },
                );
                for _ in 0..50 {
                    let q = random_q(&mut rng, &model);
                    let truth = exact.clearance(&chain, &root, &q);
                    match fast.check(&q) {
                        Ok(()) => {
                            cleared += 1;
                            assert!(
                                truth.distance >= keep,
                                "cleared at {keep} m, parry finds {truth:?} (q = {q:?})"
                            );
                        }
                        Err(contact) => {
                            refused += 1;
                            assert!((1..=7).contains(&contact.link), "{contact:?}");
                        }
                    }
                }
            }
        }
    }
    // Both answers occur, or the test shows nothing.
    assert!(
        cleared > 1000 && refused > 1000,
        "{cleared} cleared, {refused} refused"
    );
}

#[test]
fn the_sphere_check_is_not_far_more_cautious_than_parry() {
    // Clear per parry by twice the spheres' overhang (about a quarter of the
    // link radius) plus the margin: the sphere check must clear it too.
    let model = ArmModel::preset("default").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let (mut compared, mut agreed) = (0, 0);
    for _ in 0..20 {
        let arm = Standing::on_random_world(&mut rng, &model, 2, KEEP_1_CM);
        for _ in 0..100 {
            let q = random_q(&mut rng, &model);
            if arm.exact_distance(&q) >= 0.02 {
                compared += 1;
                agreed += usize::from(arm.fast.check(&q).is_ok());
            }
        }
    }
    assert!(compared > 200, "{compared}");
    assert_eq!(
        agreed, compared,
        "clear by 2 cm per parry, refused by spheres"
    );
}

#[test]
fn a_batch_reports_its_first_blocked_configuration() {
    let model = ArmModel::preset("default").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let fast = Standing::on_random_world(&mut rng, &model, 3, KEEP_1_CM).fast;
    let mut seen_blocked = 0;
    for _ in 0..200 {
        let qs: [JointVector; BATCH] = std::array::from_fn(|_| random_q(&mut rng, &model));
        let one_by_one = qs.iter().position(|q| fast.check(q).is_err());
        let together = fast.first_contact(&qs).map(|(i, _)| i);
        assert_eq!(together, one_by_one);
        seen_blocked += usize::from(one_by_one.is_some());
    }
    assert!(seen_blocked > 20);
}

#[test]
fn a_validated_edge_keeps_the_margin_between_its_samples() {
    // Dense exact checks along edges the edge check accepts.
    let model = ArmModel::preset("default").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let (margin, step) = (0.01, 0.01);
    let (mut accepted, mut ends_clear) = (0, 0);
    for _ in 0..30 {
        let arm = Standing::on_random_world(&mut rng, &model, 2, edge::sample_keep(margin, step));
        let fast = &arm.fast;
        for _ in 0..40 {
            let a = random_q(&mut rng, &model);
            let b = a + (random_q(&mut rng, &model) - a) * 0.15;
            if fast.check(&a).is_err() || fast.check(&b).is_err() {
                continue;
            }
            ends_clear += 1;
            if edge::edge_contact(fast, &a, &b, step).is_none() {
                accepted += 1;
                for i in 0..=100 {
                    let q = a + (b - a) * (i as f64 / 100.0);
                    let d = arm.exact_distance(&q);
                    assert!(d >= margin, "{d} at {i}/100");
                }
            }
        }
    }
    assert!(accepted > 50, "{accepted} of {ends_clear}");
}
