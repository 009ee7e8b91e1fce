//! The control loop allocates nothing in steady state: a counting, pooling
//! global allocator watches the loop thread through a whole two-step walk
//! (Cartesian phases with IK on every tick, joint-space transfers, latching,
//! publish and receive over iceoryx2) and sees no call to the system
//! allocator after warm-up.
use inchworm_daemon::latency::Figure;
use inchworm_daemon::rt_allocator::PoolingAllocator;
use inchworm_daemon::rt_settings::RtRequest;
use inchworm_daemon::DaemonConfig;
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::{Command, CommandClient, Node, OutcomeCode, Status, TopicSubscriber};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOCATOR: PoolingAllocator = PoolingAllocator;

fn wait_for_outcome(status: &TopicSubscriber<Status>, goal_id: u64) -> OutcomeCode {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(180) {
        if let Ok(Some(s)) = status.latest() {
            if s.last_goal_id == goal_id
                && s.goal_active == 0
                && s.last_outcome() != OutcomeCode::None
            {
                return s.last_outcome();
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("goal {goal_id} did not end");
}

#[test]
fn the_loop_thread_makes_no_system_allocation_through_a_whole_walk() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc", std::process::id());
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let out = tempfile::tempdir().unwrap();

    let sim_stop = Arc::new(AtomicBool::new(false));
    let sim = {
        let cfg = inchworm_backend::RunConfig {
            instance: instance.clone(),
            arm: model.clone(),
            world: world.clone(),
            wait: inchworm_backend::WaitMode::Event,
        };
        let stop = sim_stop.clone();
        let backend = inchworm_sim::KinematicBackend::new();
        std::thread::spawn(move || inchworm_backend::run(cfg, backend, &stop))
    };
    let daemon_stop = Arc::new(AtomicBool::new(false));
    let daemon = {
        let mut cfg = DaemonConfig::new(&instance, model, world.clone());
        cfg.out_dir = out.path().to_path_buf();
        cfg.log_events = false;
        cfg.rt = RtRequest {
            fifo_priority: None,
            lock_memory: false,
            ..RtRequest::default()
        };
        let stop = daemon_stop.clone();
        std::thread::spawn(move || inchworm_daemon::run(cfg, stop))
    };

    let node = Node::open(&instance).unwrap();
    let client = CommandClient::open(&node).unwrap();
    let status = TopicSubscriber::<Status>::open(&node).unwrap();
    let start = Instant::now();
    while !client.daemon_present() || status.latest().ok().flatten().is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "daemon did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    for base in &world.bases[1..3] {
        let r = client
            .call(&Command::step(&base.name), Duration::from_secs(60))
            .unwrap();
        assert!(r.is_accepted(), "{}", r.reason);
        assert_eq!(wait_for_outcome(&status, r.goal_id), OutcomeCode::Succeeded);
    }

    daemon_stop.store(true, Ordering::SeqCst);
    let report = daemon.join().unwrap().expect("daemon ran");
    sim_stop.store(true, Ordering::SeqCst);
    sim.join().unwrap().expect("simulator ran");

    let a = report
        .loop_report
        .steady_state_allocations
        .expect("the pooling allocator is installed");
    let ik_calls = report.loop_report.histograms.get(Figure::Ik).len();
    eprintln!(
        "steady state: {} ticks, {} IK calls, {:?}",
        a.ticks, ik_calls, a.counts
    );
    assert!(a.ticks >= 10_000, "only {} steady-state ticks", a.ticks);
    assert!(ik_calls >= 1_000, "only {ik_calls} ticks ran IK");
    assert_eq!(
        a.counts.system_allocs, 0,
        "the loop thread called the system allocator"
    );
    assert_eq!(
        a.counts.system_frees, 0,
        "the loop thread freed system memory"
    );
    // What the pool served is iceoryx2's per-sample state: at most one block per setpoint sent.
    assert!(a.counts.pool_allocs <= a.ticks + 1, "{:?}", a.counts);
}

fn start_sim(
    instance: &str,
    model: &ArmModel,
    world: &World,
) -> (
    Arc<AtomicBool>,
    std::thread::JoinHandle<Result<inchworm_backend::RunReport, inchworm_backend::RunError>>,
) {
    let cfg = inchworm_backend::RunConfig {
        instance: instance.to_string(),
        arm: model.clone(),
        world: world.clone(),
        wait: inchworm_backend::WaitMode::Event,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let backend = inchworm_sim::KinematicBackend::new();
    (
        stop,
        std::thread::spawn(move || inchworm_backend::run(cfg, backend, &flag)),
    )
}

fn wait_for_status(status: &TopicSubscriber<Status>, what: &str, done: impl Fn(&Status) -> bool) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        if let Ok(Some(s)) = status.latest() {
            if done(&s) {
                return;
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("status never showed {what}");
}

/// The fault paths: the backend lost mid-step (the goal aborts), then restarted at the
/// world's start (hold at the measured joints, latch mismatch adopted), then `reset`.
///
/// Fails today: it measured 2 system allocations and 3 system frees on the loop thread over
/// this sequence. The supervision code allocates nothing (`reason!` writes on the stack);
/// the calls come from iceoryx2 0.10 updating the loop's publisher and subscriber
/// connections when the peer's ports disappear and reappear. Run with `--ignored`.
#[test]
#[ignore = "iceoryx2 0.10 allocates on the loop thread when the backend's ports come and go"]
fn the_loop_thread_makes_no_system_allocation_through_backend_loss_and_restart() {
    use inchworm_protocol::DaemonFault;
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-faults", std::process::id());
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let out = tempfile::tempdir().unwrap();
    let (sim_stop, sim) = start_sim(&instance, &model, &world);
    let daemon_stop = Arc::new(AtomicBool::new(false));
    let daemon = {
        let mut cfg = DaemonConfig::new(&instance, model.clone(), world.clone());
        cfg.out_dir = out.path().to_path_buf();
        cfg.log_events = false;
        cfg.rt = RtRequest {
            fifo_priority: None,
            lock_memory: false,
            ..RtRequest::default()
        };
        let stop = daemon_stop.clone();
        std::thread::spawn(move || inchworm_daemon::run(cfg, stop))
    };
    let node = Node::open(&instance).unwrap();
    let client = CommandClient::open(&node).unwrap();
    let status = TopicSubscriber::<Status>::open(&node).unwrap();
    wait_for_status(&status, "a running daemon", |_| client.daemon_present());
    let r = client
        .call(
            &Command::step(&world.bases[1].name),
            Duration::from_secs(60),
        )
        .unwrap();
    assert!(r.is_accepted(), "{}", r.reason);
    assert_eq!(wait_for_outcome(&status, r.goal_id), OutcomeCode::Succeeded);

    // Lost mid-step.
    let r = client
        .call(
            &Command::step(&world.bases[2].name),
            Duration::from_secs(60),
        )
        .unwrap();
    assert!(r.is_accepted(), "{}", r.reason);
    wait_for_status(&status, "the step moving", |s| s.step_progress > 0.05);
    sim_stop.store(true, Ordering::SeqCst);
    sim.join().unwrap().expect("simulator ran");
    assert_eq!(wait_for_outcome(&status, r.goal_id), OutcomeCode::Aborted);
    wait_for_status(&status, "backend lost", |s| {
        s.fault() == Ok(DaemonFault::BackendLost)
    });

    // Restarted at the world's start: the daemon held end 1 on the wall as well.
    let (sim_stop, sim) = start_sim(&instance, &model, &world);
    wait_for_status(&status, "latch mismatch", |s| {
        s.fault() == Ok(DaemonFault::LatchMismatch)
    });
    assert!(client
        .call(&Command::reset(), Duration::from_secs(60))
        .unwrap()
        .is_accepted());
    wait_for_status(&status, "no fault", |s| s.fault() == Ok(DaemonFault::None));

    daemon_stop.store(true, Ordering::SeqCst);
    let report = daemon.join().unwrap().expect("daemon ran");
    sim_stop.store(true, Ordering::SeqCst);
    sim.join().unwrap().expect("simulator ran");
    let a = report
        .loop_report
        .steady_state_allocations
        .expect("the pooling allocator is installed");
    eprintln!("fault paths: {} ticks, {:?}", a.ticks, a.counts);
    assert_eq!(a.counts.system_allocs, 0, "{:?}", a.counts);
    assert_eq!(a.counts.system_frees, 0, "{:?}", a.counts);
}
