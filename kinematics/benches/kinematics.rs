//! Kinematics benchmark: closed-form IK (all branches, nearest branch), the
//! numeric solver, the `k` crate's Jacobian IK on the same arm (loaded from
//! our URDF) and poses, FK, and quintic evaluation. After the criterion
//! groups a summary prints each time, the ratio to the `k` solver and the
//! success rates, measured in the same run.
use criterion::{criterion_group, Criterion};
use inchworm_kinematics::{
    residuals, solve_closed_form, solve_nearest, solve_numeric, urdf::to_urdf, ArmEnd, ArmModel,
    Chain, JointQuintic, JointState, JointVector, LockedJoint, NumericIkOptions, Pose,
};
use k::InverseKinematicsSolver;
use std::hint::black_box;
use std::time::Instant;

const POSES: usize = 256;
const START_OFFSET: f64 = 0.1;

struct Case {
    q: JointVector,
    start: JointVector,
    target: Pose,
}

/// A fixed, seeded set of reachable poses (xorshift, seed 0x5eed).
fn cases(chain: &Chain) -> Vec<Case> {
    let mut state: u64 = 0x5eed;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..POSES)
        .map(|_| {
            let q = JointVector::from_fn(|_, _| -3.0 + 6.0 * next());
            let start = q + JointVector::from_fn(|_, _| START_OFFSET * (2.0 * next() - 1.0));
            Case {
                q,
                start,
                target: chain.fk(&q),
            }
        })
        .collect()
}

fn k_arm(model: &ArmModel) -> k::SerialChain<f64> {
    let path = std::env::temp_dir().join(format!("inchworm-bench-{}.urdf", std::process::id()));
    std::fs::write(&path, to_urdf(model)).unwrap();
    let chain = k::Chain::<f64>::from_urdf_file(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    k::SerialChain::try_new(chain).unwrap()
}

fn k_pose(p: &Pose) -> k::Isometry3<f64> {
    let t = p.translation.vector;
    let r = p.rotation.coords;
    k::Isometry3::from_parts(
        k::Translation3::new(t.x, t.y, t.z),
        k::UnitQuaternion::from_quaternion(k::nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn k_solver() -> k::JacobianIkSolver<f64> {
    k::JacobianIkSolver::new(1e-6, 1e-6, 0.5, 200)
}

struct Setup {
    model: ArmModel,
    chain: Chain,
    cases: Vec<Case>,
    arm: k::SerialChain<f64>,
    quintic: JointQuintic,
}

fn setup() -> Setup {
    let model = ArmModel::preset("default").unwrap();
    let chain = Chain::new(&model, ArmEnd::End0);
    let cases = cases(&chain);
    let arm = k_arm(&model);
    let quintic = JointQuintic::shortest(
        &JointState::at_rest(JointVector::zeros()),
        &JointState::at_rest(JointVector::repeat(1.0)),
        &model.limits,
        0.8,
    );
    Setup {
        model,
        chain,
        cases,
        arm,
        quintic,
    }
}

fn bench(c: &mut Criterion) {
    let s = setup();
    let mut group = c.benchmark_group("kinematics");
    let mut i = 0;
    group.bench_function("closed_form_all_branches", |b| {
        b.iter(|| {
            i = (i + 1) % POSES;
            let case = &s.cases[i];
            black_box(solve_closed_form(
                &s.chain,
                &s.model.limits,
                &case.target,
                LockedJoint::Base(case.q[0]),
            ))
        })
    });
    group.bench_function("closed_form_nearest", |b| {
        b.iter(|| {
            i = (i + 1) % POSES;
            let case = &s.cases[i];
            let previous = case.q.add_scalar(1e-4);
            black_box(solve_nearest(
                &s.chain,
                &s.model.limits,
                &case.target,
                LockedJoint::Base(case.q[0]),
                &previous,
                0.001,
            ))
        })
    });
    group.bench_function("numeric_dls", |b| {
        b.iter(|| {
            i = (i + 1) % POSES;
            let case = &s.cases[i];
            black_box(solve_numeric(
                &s.chain,
                &s.model.limits,
                &case.target,
                &case.start,
                &NumericIkOptions::default(),
            ))
        })
    });
    let solver = k_solver();
    group.bench_function("k_jacobian_ik", |b| {
        b.iter(|| {
            i = (i + 1) % POSES;
            let case = &s.cases[i];
            s.arm.set_joint_positions_clamped(case.start.as_slice());
            black_box(solver.solve(&s.arm, &k_pose(&case.target)).is_ok())
        })
    });
    group.bench_function("fk", |b| {
        b.iter(|| {
            i = (i + 1) % POSES;
            black_box(s.chain.fk(&s.cases[i].q))
        })
    });
    group.bench_function("quintic_eval", |b| {
        let mut t = 0.0;
        b.iter(|| {
            t = (t + 0.001) % s.quintic.duration;
            black_box(s.quintic.eval(black_box(t)))
        })
    });
    group.finish();
}

/// Mean time per call (ns) over the pose set, repeated, and successes.
fn measure(mut f: impl FnMut(&Case) -> bool, cases: &[Case], rounds: usize) -> (f64, usize) {
    let mut ok = 0;
    for case in cases {
        ok += usize::from(f(case));
    }
    let start = Instant::now();
    for _ in 0..rounds {
        for case in cases {
            black_box(f(case));
        }
    }
    (
        start.elapsed().as_nanos() as f64 / (rounds * cases.len()) as f64,
        ok,
    )
}

fn summary() {
    let s = setup();
    let limits = &s.model.limits;
    let solver = k_solver();
    let k = measure(
        |c| {
            s.arm.set_joint_positions_clamped(c.start.as_slice());
            solver.solve(&s.arm, &k_pose(&c.target)).is_ok()
        },
        &s.cases,
        3,
    );
    let all = measure(
        |c| match solve_closed_form(&s.chain, limits, &c.target, LockedJoint::Base(c.q[0])) {
            Ok(found) => found.as_slice().iter().all(|q| {
                let (p, r) = residuals(&s.chain, q, &c.target);
                p < 1e-9 && r < 1e-9
            }),
            Err(_) => false,
        },
        &s.cases,
        200,
    );
    let nearest = measure(
        |c| {
            solve_nearest(
                &s.chain,
                limits,
                &c.target,
                LockedJoint::Base(c.q[0]),
                &c.q.add_scalar(1e-4),
                0.001,
            )
            .is_ok()
        },
        &s.cases,
        200,
    );
    let numeric = measure(
        |c| {
            solve_numeric(
                &s.chain,
                limits,
                &c.target,
                &c.start,
                &NumericIkOptions::default(),
            )
            .is_ok()
        },
        &s.cases,
        10,
    );
    let fk = measure(
        |c| black_box(s.chain.fk(&c.q)).translation.x.is_finite(),
        &s.cases,
        2000,
    );
    let quintic = measure(
        |c| black_box(s.quintic.eval(c.q[0].abs())).q[0].is_finite(),
        &s.cases,
        2000,
    );
    println!(
        "\nsummary over {POSES} seeded reachable poses (default arm, End0 chain, joint 1 locked):"
    );
    println!(
        "{:<34} {:>12} {:>14} {:>10}",
        "method", "ns/call", "k time / ours", "success"
    );
    for (name, (ns, ok)) in [
        ("closed form, all branches", all),
        ("closed form, nearest branch", nearest),
        ("numeric DLS (start q +- 0.1)", numeric),
        ("k JacobianIkSolver (same start)", k),
        ("FK", fk),
        ("quintic eval (7 joints)", quintic),
    ] {
        println!(
            "{name:<34} {ns:>12.1} {:>14.1} {:>9.1}%",
            k.0 / ns,
            100.0 * ok as f64 / POSES as f64
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
