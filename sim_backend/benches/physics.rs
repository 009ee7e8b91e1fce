//! Physics benchmark: one rapier step of the arm, and one 1 ms backend tick
//! (setpoint applied, the world advanced, the state read) along a quintic
//! over every joint, for the default solver (4 substeps x 16 warm-started
//! iterations) and the former one (32 substeps x 1, cold) as the baseline
//! measured in the same run. After the criterion groups a summary prints the
//! tick's percentiles against the 1 ms control period, and the worst
//! tracking error, for each solver; then one step back to back against one
//! step after a sleep of most of a period, as a backend waiting by event
//! runs it (on a virtual machine a core that slept is cold).
use criterion::{criterion_group, Criterion};
use inchworm_backend::{ActiveDriver, BackendSetup, Driver};
use inchworm_kinematics::{ArmModel, JointQuintic, JointState, JointVector, World, JOINTS};
use inchworm_protocol::Setpoint;
use inchworm_sim::physics::model::RapierArm;
use inchworm_sim::{PhysicsArm, PhysicsBackend, PhysicsOptions};
use std::hint::black_box;
use std::time::{Duration, Instant};

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;
const PERIOD_US: f64 = 1_000.0;
/// The reference: 3.6 s from home to home + DELTA, still for 0.4 s, and back
/// the same way (an 8 s cycle, repeated as long as a bench runs).
const DELTA: [f64; JOINTS] = [1.5, -0.8, 1.0, 0.8, -1.0, 0.7, 1.2];
const LEG_MS: u64 = 4_000;
const TICKS: u64 = 8_000;

fn solvers() -> [(&'static str, PhysicsOptions); 2] {
    [
        ("default 4x16 warm", PhysicsOptions::default()),
        (
            "baseline 32x1 cold",
            PhysicsOptions {
                solver_iterations: 32,
                pgs_iterations: 1,
                warmstart_joints: false,
                ..PhysicsOptions::default()
            },
        ),
    ]
}

struct Tick {
    driver: ActiveDriver<PhysicsArm>,
    reference: JointQuintic,
    k: u64,
}

impl Tick {
    fn new(options: PhysicsOptions) -> Tick {
        let arm = ArmModel::preset("default").expect("default arm");
        let world = World::preset("default").expect("default world");
        let home = JointVector::from(world.home);
        let driver = Driver::new(PhysicsBackend::with_options(options))
            .start(BackendSetup::at_world_start(arm, world), T0)
            .expect("configure and activate");
        let reference = JointQuintic::with_duration(
            &JointState::at_rest(home),
            &JointState::at_rest(home + JointVector::from(DELTA)),
            3.6,
        );
        Tick {
            driver,
            reference,
            k: 0,
        }
    }

    /// One 1 ms tick; the largest joint tracking error after it (rad).
    fn tick(&mut self) -> f64 {
        self.k += 1;
        let m = self.k % (2 * LEG_MS);
        let (t, back) = if m < LEG_MS {
            (m, false)
        } else {
            (2 * LEG_MS - m, true)
        };
        let mut s = self.reference.eval(t as f64 * 1e-3);
        if back {
            s.qd = -s.qd;
        }
        let now = T0 + self.k * MS;
        let sp = Setpoint::new(
            self.k,
            now,
            s.q.into(),
            s.qd.into(),
            s.qdd.into(),
            [true, false],
        );
        self.driver.apply(&sp, now).expect("apply");
        let state = self.driver.read();
        (state.q - s.q).amax()
    }
}

fn step(c: &mut Criterion) {
    let arm = ArmModel::preset("default").expect("default arm");
    let world = World::preset("default").expect("default world");
    let mut group = c.benchmark_group("physics_step");
    for (name, options) in solvers() {
        let mut rapier = RapierArm::new(
            &arm,
            &JointVector::from(world.home),
            &inchworm_kinematics::Pose::identity(),
            &options,
        );
        group.bench_function(name, |b| b.iter(|| black_box(&mut rapier).step()));
    }
    group.finish();
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("backend_tick_1ms");
    for (name, options) in solvers() {
        let mut t = Tick::new(options);
        group.bench_function(name, |b| b.iter(|| black_box(t.tick())));
    }
    group.finish();
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() as f64 * p) as usize).min(sorted.len() - 1)]
}

fn summary() {
    println!("\nbackend tick (us) over {TICKS} ticks of the reference, against the {PERIOD_US:.0} us period");
    println!(
        "  {:<20} {:>7} {:>7} {:>7} {:>7}  {:>10} {:>14}",
        "solver", "p50", "p90", "p99", "max", "p99/period", "worst err mrad"
    );
    let mut p99s = Vec::new();
    for (name, options) in solvers() {
        let mut t = Tick::new(options);
        let mut times = Vec::with_capacity(TICKS as usize);
        let mut worst: f64 = 0.0;
        for _ in 0..TICKS {
            let start = Instant::now();
            let err = t.tick();
            times.push(start.elapsed().as_secs_f64() * 1e6);
            worst = worst.max(err);
        }
        times.sort_by(f64::total_cmp);
        let p99 = percentile(&times, 0.99);
        p99s.push(p99);
        println!(
            "  {name:<20} {:>7.1} {:>7.1} {:>7.1} {:>7.1}  {:>10.3} {:>14.2}",
            percentile(&times, 0.5),
            percentile(&times, 0.9),
            p99,
            percentile(&times, 1.0),
            p99 / PERIOD_US,
            worst * 1e3
        );
    }
    println!(
        "  default p99 / baseline p99: {:.2} (aim: p99 under a quarter of the period)",
        p99s[0] / p99s[1]
    );
}

/// One step of the default arm, `STEPS` times, sleeping `pause` before each:
/// the step's p50, p90 and p99 (us).
fn step_after(pause: Duration) -> [f64; 3] {
    const STEPS: usize = 2_000;
    let arm = ArmModel::preset("default").expect("default arm");
    let world = World::preset("default").expect("default world");
    let mut rapier = RapierArm::new(
        &arm,
        &JointVector::from(world.home),
        &inchworm_kinematics::Pose::identity(),
        &PhysicsOptions::default(),
    );
    let mut times = Vec::with_capacity(STEPS);
    for _ in 0..STEPS {
        if !pause.is_zero() {
            std::thread::sleep(pause);
        }
        let start = Instant::now();
        black_box(&mut rapier).step();
        times.push(start.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(f64::total_cmp);
    [0.5, 0.9, 0.99].map(|p| percentile(&times, p))
}

fn cold_core_summary() {
    let pause = Duration::from_micros(900);
    let hot = step_after(Duration::ZERO);
    let cold = step_after(pause);
    println!("\none physics step (us): back to back [baseline] and after a {pause:?} sleep");
    println!("  {:<26} {:>7} {:>7} {:>7}", "", "p50", "p90", "p99");
    println!(
        "  {:<26} {:>7.1} {:>7.1} {:>7.1}",
        "back to back [B]", hot[0], hot[1], hot[2]
    );
    println!(
        "  {:<26} {:>7.1} {:>7.1} {:>7.1}",
        "after a sleep", cold[0], cold[1], cold[2]
    );
    println!(
        "  {:<26} {:>7.2} {:>7.2} {:>7.2}",
        "x baseline",
        cold[0] / hot[0],
        cold[1] / hot[1],
        cold[2] / hot[2]
    );
}

criterion_group!(benches, step, tick);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
    cold_core_summary();
}
