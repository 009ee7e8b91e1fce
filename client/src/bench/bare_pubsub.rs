//! Phase 3's baseline: bare iceoryx2 publish-subscribe between two threads,
//! shaped like the daemon and the backend but doing no work. A pinger thread
//! (with the loop's real-time settings) wakes on the loop's deadline clock,
//! stamps and publishes a `Setpoint` (the daemon's own payload, so exactly its
//! size) and waits for the answer on the feedback's ready event; an echo
//! thread takes each ping (blocking on the paired event, or busy polling),
//! stamps it and answers with a `Feedback`. One-way is echo-take minus
//! ping-stamp, round trip is answer-seen minus ping-stamp: the same stamps the
//! daemon's figures use. The services live under an instance of their own.
use super::baseline_loop::latency_histogram;
use super::error::BenchError;
use hdrhistogram::Histogram;
use inchworm_daemon::rt::deadline_clock::{monotonic_ns, DeadlineClock};
use inchworm_daemon::rt::rt_settings::{self, RtRequest};
use inchworm_protocol::{
    Feedback, Node, Setpoint, TopicPublisher, TopicSpec, TopicSubscriber, JOINTS,
};
use inchworm_sim::WaitMode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// How long the pinger waits for the first answer before giving up.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest single event wait of the echo thread, so it sees the stop flag.
const ECHO_WAIT: Duration = Duration::from_millis(20);

/// What the bare publish-subscribe run measured.
pub struct BarePubSubRun {
    pub one_way: Histogram<u64>,
    pub round_trip: Histogram<u64>,
}

fn ping_spec(instance: &str) -> TopicSpec {
    let mut spec = TopicSpec::setpoints(&inchworm_protocol::ServiceNames::new(instance));
    spec.service = format!("{instance}/bench/ping");
    spec.ready_event = Some(format!("{instance}/bench/ping/ready"));
    spec
}

fn echo_spec(instance: &str) -> TopicSpec {
    let mut spec = TopicSpec::feedback(&inchworm_protocol::ServiceNames::new(instance));
    spec.service = format!("{instance}/bench/echo");
    spec.ready_event = Some(format!("{instance}/bench/echo/ready"));
    spec
}

/// Runs pinger and echo for `duration` at `rate_hz` on instance `instance`.
pub fn run(
    instance: &str,
    wait: WaitMode,
    rate_hz: f64,
    duration: Duration,
    rt: RtRequest,
) -> Result<BarePubSubRun, BenchError> {
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), BenchError>>();
    let echo = {
        let instance = instance.to_string();
        let stop = stop.clone();
        std::thread::Builder::new()
            .name("bench-echo".into())
            .spawn(move || echo(&instance, wait, &stop, ready_tx))
            .map_err(|source| BenchError::Thread {
                thread: "echo",
                source,
            })?
    };
    let ready = ready_rx.recv().unwrap_or(Err(BenchError::EchoNotReady));
    let pinger = match ready {
        Ok(()) => {
            let instance = instance.to_string();
            std::thread::Builder::new()
                .name("bench-pinger".into())
                .spawn(move || ping(&instance, rate_hz, duration, rt))
                .map_err(|source| BenchError::Thread {
                    thread: "pinger",
                    source,
                })
        }
        Err(e) => Err(e),
    };
    let result = match pinger {
        Ok(handle) => handle
            .join()
            .unwrap_or(Err(BenchError::Panicked { thread: "pinger" })),
        Err(e) => Err(e),
    };
    stop.store(true, Ordering::SeqCst);
    let echo_result = echo
        .join()
        .unwrap_or(Err(BenchError::Panicked { thread: "echo" }));
    let run = result?;
    echo_result?;
    Ok(run)
}

fn echo(
    instance: &str,
    wait: WaitMode,
    stop: &AtomicBool,
    ready: mpsc::Sender<Result<(), BenchError>>,
) -> Result<(), BenchError> {
    let opened = (|| {
        let node = Node::open_named(instance, "bench-echo")?;
        let pings = TopicSubscriber::<Setpoint>::open_with(&node, &ping_spec(instance))?;
        let answers = TopicPublisher::<Feedback>::open_with(&node, &echo_spec(instance))?;
        Ok((node, pings, answers))
    })();
    let (_node, pings, answers) = match opened {
        Ok(ports) => {
            let _ = ready.send(Ok(()));
            ports
        }
        Err(source) => {
            // The run reports it (it waits on `ready` before the pinger starts).
            let _ = ready.send(Err(BenchError::EchoPorts {
                instance: instance.to_string(),
                source,
            }));
            return Ok(());
        }
    };
    while !stop.load(Ordering::Relaxed) {
        let received = match wait {
            WaitMode::Event => pings.wait(ECHO_WAIT)?,
            WaitMode::Poll => {
                let sample = pings.try_recv()?;
                if sample.is_none() {
                    std::hint::spin_loop();
                }
                sample
            }
        };
        let Some(sp) = received else { continue };
        let received_ns = monotonic_ns();
        let answer = Feedback {
            seq: sp.seq,
            setpoint_sent_ns: sp.sent_ns,
            received_ns,
            sent_ns: monotonic_ns(),
            q: sp.q,
            qd: sp.qd,
            ..Feedback::empty()
        };
        // A lost answer shows as a missing round trip; nothing to do here.
        let _ = answers.send_and_notify(&answer);
    }
    Ok(())
}

fn ping(
    instance: &str,
    rate_hz: f64,
    duration: Duration,
    rt: RtRequest,
) -> Result<BarePubSubRun, BenchError> {
    // The pinger plays the control loop: it gets the loop's real-time settings.
    rt_settings::apply(&rt);
    let node = Node::open_named(instance, "bench-pinger")?;
    let pings = TopicPublisher::<Setpoint>::open_with(&node, &ping_spec(instance))?;
    let answers = TopicSubscriber::<Feedback>::open_with(&node, &echo_spec(instance))?;
    let zeros = [0.0; JOINTS];
    let mut seq = 0u64;
    let send = |seq: u64| {
        let sent_ns = monotonic_ns();
        let _ = pings.send_and_notify(&Setpoint::new(
            seq, sent_ns, zeros, zeros, zeros, [false; 2],
        ));
        sent_ns
    };

    // Until the echo answers, pings may be lost to connection set-up: not measured.
    let connect_deadline = Instant::now() + CONNECT_TIMEOUT;
    loop {
        seq += 1;
        send(seq);
        if answers.wait(Duration::from_millis(10))?.is_some() {
            break;
        }
        if Instant::now() >= connect_deadline {
            return Err(BenchError::NoEcho {
                instance: instance.to_string(),
                seconds: CONNECT_TIMEOUT.as_secs_f64(),
            });
        }
    }
    std::thread::sleep(Duration::from_millis(20));
    while answers.try_recv()?.is_some() {}
    let first_measured = seq + 1;

    let mut one_way = latency_histogram();
    let mut round_trip = latency_histogram();
    let mut record = |fb: &Feedback, awaited: Option<(u64, u64)>| {
        if fb.seq >= first_measured {
            one_way.saturating_record(fb.received_ns.saturating_sub(fb.setpoint_sent_ns).max(1));
        }
        if let Some((s, sent_ns)) = awaited {
            if fb.seq == s {
                round_trip.saturating_record(monotonic_ns().saturating_sub(sent_ns).max(1));
            }
        }
    };
    let period_ns = (1e9 / rate_hz).round() as u64;
    let start = monotonic_ns();
    let end = start + duration.as_nanos() as u64;
    let mut clock = DeadlineClock::new(period_ns, start);
    loop {
        let wake = clock.wait();
        // Late answers to earlier pings: one-way only, as the daemon does.
        while let Some(fb) = answers.try_recv()? {
            record(&fb, None);
        }
        seq += 1;
        let sent_ns = send(seq);
        let budget = clock
            .next_deadline_ns()
            .saturating_sub(monotonic_ns())
            .saturating_sub(period_ns / 10);
        if budget > 0 {
            if let Some(fb) = answers.wait(Duration::from_nanos(budget))? {
                record(&fb, Some((seq, sent_ns)));
            }
        }
        if wake.woke_ns >= end {
            break;
        }
    }
    Ok(BarePubSubRun {
        one_way,
        round_trip,
    })
}
