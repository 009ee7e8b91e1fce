//! What the real-time calls allocate once the ports are open: a counting global allocator
//! watches the calling thread while they run in a steady state.
//!
//! Receiving, notifying and waiting allocate nothing. Sending makes exactly one small
//! allocation per sample, inside iceoryx2 0.10 itself: `Publisher::loan_uninit` boxes an
//! `Rc` for the loaned sample's shared state (`SampleMutUninit::new` ->
//! `ChunkMutSharedState::new`), freed again when the sample is sent. There is no public
//! iceoryx2 0.10 path around it (`send_copy` loans the same way), so the test pins it at
//! one per send: anything more is ours and fails the test.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use inchworm_protocol::{
    DaemonEvent, EventListener, EventNotifier, Feedback, Node, Setpoint, TopicPublisher,
    TopicSubscriber, JOINTS,
};

struct CountingAllocator;

// Both the switch and the count are per thread: the tests of this file run in
// parallel threads, and one test's sends must not count against another's window.
thread_local! {
    static WATCHING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count_if_watching() {
    // `try_with`: thread-local storage may be gone while a thread shuts down.
    if WATCHING.try_with(|w| w.get()).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_if_watching();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_if_watching();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Runs `work` and returns how many allocations this thread made meanwhile.
fn allocations_during(work: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|a| a.get());
    WATCHING.with(|w| w.set(true));
    work();
    WATCHING.with(|w| w.set(false));
    ALLOCATIONS.with(|a| a.get()) - before
}

/// A node of this test process, named after `test`.
fn test_node(test: &str) -> Node {
    Node::open(&format!("inchworm-test-{}-{test}", std::process::id())).unwrap()
}

/// A setpoint holding the joints at 0.1 rad, end 0's magnet on.
fn held_setpoint() -> Setpoint {
    Setpoint::new(
        1,
        0,
        [0.1; JOINTS],
        [0.0; JOINTS],
        [0.0; JOINTS],
        [true, false],
    )
}

#[test]
fn the_real_time_calls_allocate_nothing_in_a_steady_state() {
    inchworm_protocol::set_log_level_quiet();
    let node = test_node("allocation");
    let setpoints_out = TopicPublisher::<Setpoint>::open(&node).unwrap();
    let setpoints_in = TopicSubscriber::<Setpoint>::open(&node).unwrap();
    let feedback_out = TopicPublisher::<Feedback>::open(&node).unwrap();
    let feedback_in = TopicSubscriber::<Feedback>::open(&node).unwrap();
    let events_out = EventNotifier::open(&node).unwrap();
    let events_in = EventListener::open(&node).unwrap();
    let setpoint = held_setpoint();

    let tick = |seq: u64| {
        let mut sp = setpoint;
        sp.seq = seq;
        sp.sent_ns = inchworm_protocol::monotonic_ns();
        setpoints_out.send_and_notify(&sp).unwrap();
        let got = setpoints_in.latest().unwrap().expect("setpoint arrives");
        got.validate().unwrap();
        let feedback = Feedback {
            version: got.version,
            magnet_on: got.magnet_on,
            latched: [1, 0],
            latched_base: [0, -1],
            seq: got.seq,
            setpoint_sent_ns: got.sent_ns,
            received_ns: inchworm_protocol::monotonic_ns(),
            sent_ns: inchworm_protocol::monotonic_ns(),
            q: got.q,
            qd: got.qd,
            ..Feedback::empty()
        };
        feedback_out.send(&feedback).unwrap();
        feedback_out.notify().unwrap();
        assert_eq!(feedback_in.try_recv().unwrap().map(|f| f.seq), Some(seq));
        events_out.notify(DaemonEvent::StatusUpdated).unwrap();
        assert_eq!(
            events_in.try_wait().unwrap(),
            Some(DaemonEvent::StatusUpdated)
        );
        assert_eq!(events_in.try_wait().unwrap(), None);
    };

    // Warm up: connections are made on the first sends.
    for seq in 0..10 {
        tick(seq);
    }
    const TICKS: u64 = 1000;
    let allocations = allocations_during(|| {
        for seq in 10..10 + TICKS {
            tick(seq);
        }
    });
    // Two sends per tick (setpoint, feedback), one iceoryx2 sample handle each.
    let sends = 2 * TICKS as usize;
    assert_eq!(
        allocations, sends,
        "the steady-state path allocated {allocations} times for {sends} sends"
    );
}

#[test]
fn receiving_notifying_and_waiting_allocate_nothing() {
    let node = test_node("allocation-receive");
    let setpoints_out = TopicPublisher::<Setpoint>::open(&node).unwrap();
    let setpoints_in = TopicSubscriber::<Setpoint>::open(&node).unwrap();
    let events_out = EventNotifier::open(&node).unwrap();
    let events_in = EventListener::open(&node).unwrap();
    let setpoint = held_setpoint();

    for round in 0..200 {
        setpoints_out.send(&setpoint).unwrap();
        setpoints_out.send(&setpoint).unwrap();
        let allocations = allocations_during(|| {
            setpoints_out.notify().unwrap();
            assert!(setpoints_in.try_recv().unwrap().is_some());
            assert!(setpoints_in.latest().unwrap().is_some());
            assert!(setpoints_in.latest().unwrap().is_none());
            events_out.notify(DaemonEvent::GoalFinished).unwrap();
            assert_eq!(
                events_in.try_wait().unwrap(),
                Some(DaemonEvent::GoalFinished)
            );
            assert_eq!(events_in.try_wait().unwrap(), None);
            let _ = inchworm_protocol::monotonic_ns();
        });
        // The first rounds may still be making connections.
        if round >= 10 {
            assert_eq!(
                allocations, 0,
                "round {round} allocated {allocations} times"
            );
        }
    }
}
