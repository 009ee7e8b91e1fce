//! A backend the test plays itself, in-process over real iceoryx2: it follows every
//! setpoint exactly, starts as the world does (end 0 latched on the first base, home
//! pose), never latches a free end (a magnet on there reports `latch_failed`, as outside
//! a capture envelope), and lets the test script faults: a fault code in the feedback, or
//! joints that stop following.
use inchworm_kinematics::World;
use inchworm_protocol::{
    monotonic_ns, FaultCode, Feedback, Node, Reason, Setpoint, TopicPublisher, TopicSubscriber,
};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// What the test may change while the backend runs.
#[derive(Default)]
pub struct Script {
    /// A [`FaultCode`] to report from now on (0: healthy).
    pub fault: AtomicU8,
    /// When set, the joints stop following the setpoints.
    pub frozen: AtomicBool,
    /// Setpoints answered so far.
    pub answered: AtomicU64,
    stop: AtomicBool,
}

/// The running backend; stops when dropped.
pub struct ScriptedBackend {
    pub script: Arc<Script>,
    thread: Option<JoinHandle<()>>,
}

impl ScriptedBackend {
    pub fn start(instance: &str, world: &World) -> ScriptedBackend {
        let script = Arc::new(Script::default());
        let (instance, home, s) = (instance.to_string(), world.home, script.clone());
        let thread = std::thread::spawn(move || run(&instance, home, &s));
        ScriptedBackend {
            script,
            thread: Some(thread),
        }
    }

    pub fn set_fault(&self, code: FaultCode) {
        self.script.fault.store(code as u8, Ordering::SeqCst);
    }
}

impl Drop for ScriptedBackend {
    fn drop(&mut self) {
        self.script.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(instance: &str, home: [f64; 7], script: &Script) {
    inchworm_protocol::set_log_level_quiet();
    let node = Node::open(instance).expect("node");
    let setpoints = TopicSubscriber::<Setpoint>::open(&node).expect("setpoint subscriber");
    let feedback = TopicPublisher::<Feedback>::open(&node).expect("feedback publisher");
    let mut fb = Feedback::empty();
    fb.latched = [1, 0];
    fb.latched_base = [0, -1];
    fb.magnet_on = [1, 0];
    fb.q = home;
    fb.backend_incarnation = inchworm_protocol::new_incarnation_id();
    let mut last_sent = 0u64;
    while !script.stop.load(Ordering::SeqCst) {
        let code = script.fault.load(Ordering::SeqCst);
        fb.fault_code = code;
        fb.fault_detail = if code == 0 {
            Reason::empty()
        } else {
            Reason::new("scripted by the test")
        };
        let now = monotonic_ns();
        match setpoints.try_recv().expect("receive") {
            Some(sp) => {
                if !script.frozen.load(Ordering::SeqCst) {
                    fb.q = sp.q;
                }
                fb.magnet_on = sp.magnet_on;
                // It never latches a free end: a magnet on there fails, as outside an envelope.
                for end in 0..2 {
                    fb.latch_failed[end] = (sp.magnet_on[end] != 0 && fb.latched[end] == 0) as u8;
                }
                fb.seq = sp.seq;
                fb.setpoint_sent_ns = sp.sent_ns;
                fb.received_ns = now;
                script.answered.fetch_add(1, Ordering::SeqCst);
            }
            None if now.saturating_sub(last_sent) > 100_000_000 => {
                fb.seq = 0;
                fb.setpoint_sent_ns = 0;
                fb.received_ns = now;
            }
            None => {
                std::thread::sleep(Duration::from_micros(100));
                continue;
            }
        }
        fb.sent_ns = monotonic_ns();
        let _ = feedback.send_and_notify(&fb);
        last_sent = fb.sent_ns;
    }
}
