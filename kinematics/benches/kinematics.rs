//! Kinematics benchmark: closed-form IK (all branches, nearest branch), the
//! numeric solver, the `k` crate's Jacobian IK on the same arm (loaded from
//! our URDF) and poses, FK, and quintic evaluation. After the criterion
//! groups a summary prints each time at the 10th and 50th percentile of
//! rounds over all poses (on a loaded machine criterion's figures are mostly
//! the other processes' share of the CPU), the ratio to the `k` solver and
//! the success rates, measured in the same run: for the closed form, every
//! branch checked again by the full FK and the generating configuration
//! found among the branches.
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

/// What `measure` found: time per call (ns) at the 10th and 50th
/// percentile of its rounds, and the successes over the pose set.
struct Figures {
    p10: f64,
    p50: f64,
    ok: usize,
}

/// Time per call over the whole pose set, once per round: a round is short
/// (a few hundred microseconds for the closed form), so on a loaded machine
/// most rounds run unpreempted and the low percentiles show the code, the
/// median the machine.
fn measure(mut f: impl FnMut(&Case) -> bool, cases: &[Case], rounds: usize) -> Figures {
    let mut ok = 0;
    for case in cases {
        ok += usize::from(f(case));
    }
    let mut per_call: Vec<f64> = (0..rounds)
        .map(|_| {
            let start = Instant::now();
            for case in cases {
                black_box(f(case));
            }
            start.elapsed().as_nanos() as f64 / cases.len() as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    let at = |fraction: f64| per_call[((rounds - 1) as f64 * fraction).round() as usize];
    Figures {
        p10: at(0.1),
        p50: at(0.5),
        ok,
    }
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
        5,
    );
    let (verified, generating) = verify_closed_form(&s);
    let mut all = measure(
        |c| solve_closed_form(&s.chain, limits, &c.target, LockedJoint::Base(c.q[0])).is_ok(),
        &s.cases,
        200,
    );
    all.ok = all.ok.min(verified);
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
    print_summary(
        &[
            ("closed form, all branches", &all),
            ("closed form, nearest branch", &nearest),
            ("numeric DLS (start q +- 0.1)", &numeric),
            ("k JacobianIkSolver (same start)", &k),
            ("FK", &fk),
            ("quintic eval (7 joints)", &quintic),
        ],
        &k,
        verified,
        generating,
    );
}

/// Outside the timing: every closed-form branch checked again by the full FK (the poses
/// whose branches all pass), and the generating configuration looked for among the
/// branches (the poses where it is found).
fn verify_closed_form(s: &Setup) -> (usize, usize) {
    let (mut verified, mut generating) = (0, 0);
    for c in &s.cases {
        let locked = LockedJoint::Base(c.q[0]);
        if let Ok(found) = solve_closed_form(&s.chain, &s.model.limits, &c.target, locked) {
            verified += usize::from(found.as_slice().iter().all(|q| {
                let (p, r) = residuals(&s.chain, q, &c.target);
                p < 1e-9 && r < 1e-9
            }));
            generating += usize::from(found.as_slice().iter().any(|q| same_angles(q, &c.q)));
        }
    }
    (verified, generating)
}

/// The summary table: each method's figures and its ratio against k's.
fn print_summary(rows: &[(&str, &Figures)], k: &Figures, verified: usize, generating: usize) {
    println!(
        "\nsummary over {POSES} seeded reachable poses (default arm, End0 chain, joint 1 locked);\n\
         ns per call at the 10th and 50th percentile of the rounds over all poses:"
    );
    println!(
        "{:<34} {:>10} {:>10} {:>16} {:>10}",
        "method", "p10 ns", "p50 ns", "k p50 / ours p50", "success"
    );
    for &(name, figures) in rows {
        println!(
            "{name:<34} {:>10.1} {:>10.1} {:>16.1} {:>9.1}%",
            figures.p10,
            figures.p50,
            k.p50 / figures.p50,
            100.0 * figures.ok as f64 / POSES as f64
        );
    }
    println!(
        "closed form, all branches: every branch within 1e-9 by the full FK for {verified} of \
         {POSES} poses; the generating configuration among the branches for {generating} of {POSES} \
         ({:.1}%)",
        100.0 * generating as f64 / POSES as f64
    );
}

/// Whether `a` and `b` are the same joint angles up to whole turns (1e-6).
fn same_angles(a: &JointVector, b: &JointVector) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| {
        let d = (x - y).rem_euclid(std::f64::consts::TAU);
        d.min(std::f64::consts::TAU - d) < 1e-6
    })
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
