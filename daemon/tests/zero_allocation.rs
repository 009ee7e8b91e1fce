//! The control loop allocates nothing after warm-up, on every path: a
//! counting, pooling global allocator watches the loop thread and sees no call
//! to the system allocator through
//! - a whole two-step walk (Cartesian phases with IK on every tick,
//!   joint-space transfers, latching, publish and receive over iceoryx2, and
//!   the sleep on the feedback topic's ready event until each setpoint's
//!   feedback arrives: `feedback_wait`);
//! - a stop in the middle of a step;
//! - the backend lost in the middle of a step (its ports gone, no feedback);
//! - a backend that refuses setpoints, then reports a fault in
//!   `Feedback.fault_code`.
//!
//! Each case runs its own daemon, so its counts are its own.
use inchworm_daemon::records::latency::Figure;
use inchworm_daemon::rt::rt_allocator::PoolingAllocator;
use inchworm_daemon::{DaemonReport, OutDir};
use inchworm_hosting::{HostedBackend, HostedStation, StationSpec};
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::{
    Command, CommandClient, FaultCode, Feedback, Node, OutcomeCode, Reason, Setpoint,
    SetpointVerdict, Status, TopicPublisher, TopicSubscriber,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOCATOR: PoolingAllocator = PoolingAllocator;

type Stop = Arc<AtomicBool>;

/// The simulator every case but the scripted one hosts.
const SIMULATOR: &str = "kinematic";

fn presets() -> (ArmModel, World) {
    (
        ArmModel::preset("default").unwrap(),
        World::preset("default").unwrap(),
    )
}

/// A hosted daemon (and simulator, unless the test plays the backend), and a client of it.
struct Daemon {
    station: HostedStation,
    client: CommandClient,
    status: TopicSubscriber<Status>,
    _out: tempfile::TempDir,
    _node: Node,
}

impl Daemon {
    /// The daemon and the kinematic simulator on `instance`, once the loop runs.
    fn start(instance: &str) -> Daemon {
        Daemon::hosting(instance, HostedBackend::Simulator(SIMULATOR.into()))
    }

    /// The daemon with `backend` on `instance`, once the loop runs.
    fn hosting(instance: &str, backend: HostedBackend) -> Daemon {
        let (model, world) = presets();
        let out = tempfile::tempdir().unwrap();
        let mut spec = StationSpec::new(instance, model, world);
        spec.backend = backend;
        spec.out_dir = Some(OutDir::Exactly(out.path().to_path_buf()));
        let station = HostedStation::start(spec).expect("the station started");
        let node = Node::open(instance).unwrap();
        let client = CommandClient::open(&node).unwrap();
        let status = TopicSubscriber::<Status>::open(&node).unwrap();
        Daemon {
            station,
            client,
            status,
            _out: out,
            _node: node,
        }
    }

    /// The simulator goes: its loop ends and its ports close.
    fn stop_simulator(&mut self) {
        self.station.stop_backend().expect("the simulator ran");
    }

    /// A new simulator incarnation on the same instance.
    fn restart_simulator(&mut self) {
        self.station
            .start_backend(SIMULATOR)
            .expect("the simulator started");
    }

    fn step(&self, base: &str) -> u64 {
        let r = self
            .client
            .call(&Command::step(base).unwrap(), Duration::from_secs(60))
            .unwrap();
        assert!(r.is_accepted(), "{}", r.reason);
        r.goal_id
    }

    fn outcome(&self, goal_id: u64) -> OutcomeCode {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(180) {
            if let Ok(Some(s)) = self.status.latest() {
                if s.last_goal_id == goal_id
                    && s.goal_active == 0
                    && s.last_outcome() != Ok(OutcomeCode::None)
                {
                    eprintln!("goal {goal_id} ended: {}", s.last_reason);
                    return s.last_outcome().expect("a known outcome code");
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("goal {goal_id} did not end");
    }

    fn finish(self) -> DaemonReport {
        self.station
            .stop()
            .expect("daemon and simulator ran")
            .daemon
    }
}

/// The loop thread's steady-state counts: no system allocation, no system free. The pool
/// serves iceoryx2's per-sample state (one block per setpoint sent) and, when a peer goes
/// or comes, the connection state iceoryx2 drops or builds: at most `reconnect_blocks` more.
fn assert_no_system_allocation(
    case: &str,
    report: &DaemonReport,
    min_ticks: u64,
    reconnect_blocks: u64,
) {
    let a = report
        .loop_report
        .steady_state_allocations
        .expect("the pooling allocator is installed");
    eprintln!("{case}: {} steady-state ticks, {:?}", a.ticks, a.counts);
    assert!(
        a.ticks >= min_ticks,
        "{case}: only {} steady-state ticks",
        a.ticks
    );
    assert_eq!(
        (a.counts.system_allocs, a.counts.system_frees),
        (0, 0),
        "{case}: the loop thread called the system allocator"
    );
    assert!(
        a.counts.pool_allocs <= a.ticks + 1 + reconnect_blocks,
        "{case}: {:?}",
        a.counts
    );
}

#[test]
fn the_loop_thread_makes_no_system_allocation_through_a_whole_walk() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-walk", std::process::id());
    let daemon = Daemon::start(&instance);
    for base in ["wall", "ceiling"] {
        let goal = daemon.step(base);
        assert_eq!(daemon.outcome(goal), OutcomeCode::Succeeded);
    }
    let report = daemon.finish();

    let ik_calls = report.loop_report.histograms.get(Figure::Ik).len();
    assert!(ik_calls >= 1_000, "only {ik_calls} ticks ran IK");
    // The feedback wait ran and woke on feedback: most setpoints' round trips were taken
    // inside it (a round trip is recorded only there).
    let round_trips = report.loop_report.histograms.get(Figure::RoundTrip).len();
    let sent = report.loop_report.counters.setpoints_sent;
    assert!(
        round_trips * 2 >= sent,
        "only {round_trips} of {sent} setpoints' feedback was awaited"
    );
    // The two steps take about 8,000 ticks since transfers are searched paths (before,
    // over 10,000): the bound says the whole walk ran in steady state, not a tick count.
    assert_no_system_allocation("walk", &report, 6_000, 0);
}

#[test]
fn a_stop_in_the_middle_of_a_step_allocates_nothing() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-stop", std::process::id());
    let daemon = Daemon::start(&instance);
    std::thread::sleep(Duration::from_millis(600)); // past the warm-up
    let goal = daemon.step("wall");
    std::thread::sleep(Duration::from_millis(800));
    let r = daemon
        .client
        .call(&Command::stop(), Duration::from_secs(10))
        .unwrap();
    assert!(r.is_accepted(), "{}", r.reason);
    assert_eq!(daemon.outcome(goal), OutcomeCode::Aborted);
    let report = daemon.finish();
    assert_no_system_allocation("stop", &report, 300, 0);
}

#[test]
fn losing_the_backend_in_the_middle_of_a_step_allocates_nothing() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-loss", std::process::id());
    let mut daemon = Daemon::start(&instance);
    std::thread::sleep(Duration::from_millis(600)); // past the warm-up
    let goal = daemon.step("wall");
    std::thread::sleep(Duration::from_millis(800));
    daemon.stop_simulator();
    assert_eq!(daemon.outcome(goal), OutcomeCode::Aborted);
    std::thread::sleep(Duration::from_millis(1_000)); // the loop runs on without feedback
    let report = daemon.finish();
    assert_no_system_allocation("backend loss", &report, 500, 16);
}

/// Setpoints the scripted backend answers before it stops answering faults.
const SCRIPT_SETPOINTS: u64 = 2_200;

/// What the scripted backend answers to its `n`-th setpoint: healthy, then refusals
/// (setpoints 700 to 1199), then a drive fault (1200 to 1699), then healthy again.
fn scripted_reply(n: u64, sp: &Setpoint, home: &[f64]) -> Feedback {
    let mut fb = Feedback::empty();
    fb.latched = [1, 0];
    fb.magnet_on = [1, 0];
    fb.latched_base = [0, -1];
    fb.q.copy_from_slice(home);
    fb.seq = sp.seq;
    fb.setpoint_sent_ns = sp.sent_ns;
    fb.backend_incarnation = 7;
    if (700..1_200).contains(&n) {
        fb.verdict = SetpointVerdict::RejectedOutsideLimits as u8;
    } else if (1_200..1_700).contains(&n) {
        fb.fault_code = FaultCode::DriveFault as u8;
        fb.fault_detail = Reason::new("joint 3 drive reports an overcurrent");
    }
    fb
}

#[test]
fn refused_setpoints_and_a_backend_fault_allocate_nothing() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-fault", std::process::id());
    let stop = Stop::default();
    let answered = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let backend = {
        let (instance, stop, answered) = (instance.clone(), stop.clone(), answered.clone());
        let home = presets().1.home;
        std::thread::spawn(move || {
            let node = Node::open_named(&instance, "scripted-backend").unwrap();
            let setpoints = TopicSubscriber::<Setpoint>::open(&node).unwrap();
            let feedback = TopicPublisher::<Feedback>::open(&node).unwrap();
            let idle = Setpoint::new(0, 0, [0.0; 7], [0.0; 7], [0.0; 7], [true, false]);
            while !stop.load(Ordering::SeqCst) {
                // Answer every setpoint; announce itself every 10 ms until one arrives.
                match setpoints.wait(Duration::from_millis(10)).unwrap() {
                    Some(sp) => {
                        let n = answered.fetch_add(1, Ordering::SeqCst);
                        feedback
                            .send_and_notify(&scripted_reply(n, &sp, &home))
                            .unwrap()
                    }
                    None => feedback
                        .send_and_notify(&scripted_reply(0, &idle, &home))
                        .unwrap(),
                }
            }
        })
    };
    let daemon = Daemon::hosting(&instance, HostedBackend::External);
    let start = Instant::now();
    while answered.load(Ordering::SeqCst) < SCRIPT_SETPOINTS {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the loop stalled"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let report = daemon.finish();
    stop.store(true, Ordering::SeqCst);
    backend.join().unwrap();
    assert!(
        report.loop_report.counters.setpoints_refused_by_backend > 100,
        "{:?}",
        report.loop_report.counters
    );
    assert_no_system_allocation("refused setpoints and a backend fault", &report, 1_500, 0);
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

/// The backend lost mid-step (the goal aborts), then restarted at the world's
/// start (hold at the measured joints, latch mismatch raised), then `reset`:
/// the reconnection included.
#[test]
fn backend_loss_restart_and_reset_allocate_nothing() {
    use inchworm_protocol::DaemonFault;
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-restart", std::process::id());
    let mut daemon = Daemon::start(&instance);
    let goal = daemon.step("wall");
    assert_eq!(daemon.outcome(goal), OutcomeCode::Succeeded);

    // Lost mid-step.
    let goal = daemon.step("ceiling");
    wait_for_status(&daemon.status, "the step moving", |s| {
        s.step_progress > 0.05
    });
    daemon.stop_simulator();
    assert_eq!(daemon.outcome(goal), OutcomeCode::Aborted);
    wait_for_status(&daemon.status, "backend lost", |s| {
        s.fault() == Ok(DaemonFault::BackendLost)
    });

    // Restarted at the world's start: the daemon held end 1 on the wall as well.
    daemon.restart_simulator();
    wait_for_status(&daemon.status, "latch mismatch", |s| {
        s.fault() == Ok(DaemonFault::LatchMismatch)
    });
    assert!(daemon
        .client
        .call(&Command::reset(), Duration::from_secs(60))
        .unwrap()
        .is_accepted());
    wait_for_status(&daemon.status, "no fault", |s| {
        s.fault() == Ok(DaemonFault::None)
    });

    let report = daemon.finish();
    assert_no_system_allocation("backend loss, restart and reset", &report, 1_000, 400);
}

#[test]
fn jogs_a_deadman_hold_and_an_emergency_stop_allocate_nothing() {
    inchworm_protocol::set_log_level_quiet();
    let instance = format!("t{}-zero-alloc-jog", std::process::id());
    let daemon = Daemon::start(&instance);
    // Let the warm-up pass, so the jogs run in the steady state.
    std::thread::sleep(Duration::from_millis(800));
    let call = |cmd: Command| {
        let r = daemon.client.call(&cmd, Duration::from_secs(10)).unwrap();
        assert!(r.is_accepted(), "{}", r.reason);
    };
    // A joint jog held for 1 s (a command every 50 ms), then the deadman's hold.
    for _ in 0..20 {
        call(Command::jog_joint(1, 0.2, 0));
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(800));
    // A Cartesian jog in the end's frame, then the hold.
    for _ in 0..20 {
        call(Command::jog_cartesian(
            [0.0, 0.0, 0.02],
            [0.0; 3],
            inchworm_protocol::JogFrameCode::End,
            0,
        ));
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(800));
    // A jog cut short by the emergency stop, braked, released and reset.
    call(Command::jog_joint(2, -0.2, 0));
    std::thread::sleep(Duration::from_millis(100));
    call(Command::emergency_stop());
    wait_for_status(&daemon.status, "braked", |s| s.brakes_engaged != 0);
    call(Command::emergency_stop_release());
    std::thread::sleep(Duration::from_millis(50));
    call(Command::reset());
    wait_for_status(&daemon.status, "clear", |s| {
        s.estop == 0 && s.brakes_engaged == 0
    });
    // The loop took every jog command (the two held jogs and the one cut short).
    wait_for_status(&daemon.status, "41 jog commands taken", |s| {
        s.jog_commands >= 41
    });
    let report = daemon.finish();
    assert_no_system_allocation("jog and estop", &report, 3_000, 0);
}
