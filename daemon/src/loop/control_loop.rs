//! The fixed-rate control loop. Per tick: wake at the absolute deadline, take
//! the newest feedback and any new goal, let supervision judge the backend,
//! advance the step machine, publish one setpoint and notify the backend, hand
//! off telemetry, then sleep until that setpoint's feedback arrives (woken by
//! the backend's notify, `feedback_wait`) or shortly before the next deadline,
//! and record the timings. Every timeout it sleeps with is an absolute
//! CLOCK_MONOTONIC deadline in nanoseconds (never a listener's own timeout,
//! which the kernel rounds to its tick), so the backend being silent, slow or
//! gone does not change its timing. After start-up it allocates nothing, takes
//! no locks and writes nothing but shared memory.
use crate::config::DaemonConfig;
use crate::r#loop::emergency_stop::{EmergencyStop, EstopReset};
use crate::r#loop::feedback_wait::{wait_ready_until, Woke};
use crate::r#loop::goals_and_state::{Handoff, LoopEvent, LoopSnapshot};
use crate::r#loop::jog::{JogStop, Jogger};
use crate::r#loop::step_machine::{FeedbackView, GoalEnd, StartRefusal, StepMachine, TickOutput};
use crate::r#loop::supervision::{
    Action, ActiveFault, GoalActivity, SetupFingerprints, SetupMismatch, Supervisor,
};
use crate::records::latch_trend::LatchTrend;
use crate::records::latency::{Figure, LatencyHistograms};
use crate::records::telemetry::{TelemetryRecord, TelemetrySender};
use crate::rt::deadline_clock::{monotonic_ns, DeadlineClock, Wake};
use crate::rt::rt_allocator::{self, AllocationCounts};
use crate::rt::rt_settings::{self, RtReport};
use inchworm_kinematics::{ArmEnd, Chain, JointVector, Pose, World};
use inchworm_planner::stance::{latched_bases_of, AdoptError, Stance};
use inchworm_protocol::reason;

use super::abort::Abort;
use inchworm_protocol::{
    EmergencyStopSource, Feedback, Node, OpenError, OutcomeCode, Reason, Setpoint, SetpointVerdict,
    TopicPublisher, TopicSubscriber,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LoopError {
    #[error("cannot open the control loop's ports on instance `{instance}`: {source}")]
    Ports {
        instance: String,
        #[source]
        source: OpenError,
    },
    #[error("no backend answered on instance `{instance}` within {waited_s:.1} s: is armsim or armhw running with --instance {instance}?")]
    NoBackend { instance: String, waited_s: f64 },
    #[error("cannot take the arm's state from the backend on instance `{instance}` (latched bases {bases:?}): {source}")]
    Adopt {
        instance: String,
        bases: [i32; 2],
        #[source]
        source: AdoptError,
    },
    #[error("the backend on instance `{instance}` runs another {} than this daemon: start armd and the backend with the same --arm and --world", .differs.parts())]
    SetupMismatch {
        instance: String,
        differs: SetupMismatch,
    },
    #[error(transparent)]
    Rate(#[from] crate::config::rate_bound::RateOutOfBounds),
}

/// The part of each period, before the next deadline, in which the loop no longer waits
/// for feedback but sleeps to the deadline on its clock (a tenth: feedback that comes
/// later is taken at the start of the next tick).
const FEEDBACK_WAIT_END_DIVISOR: u64 = 10;

/// The setpoint whose feedback the loop waits for: its number and when it was sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct AwaitedFeedback {
    seq: u64,
    sent_ns: u64,
}

/// Ticks before the steady state begins (ports warmed, first samples exchanged).
pub const WARMUP_TICKS: u64 = 500;
/// Pool blocks for the loop thread's small allocations (see `rt_allocator`).
const POOL_BLOCKS: usize = 1024;

/// Allocations made on the loop thread from the end of warm-up to the loop's exit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct SteadyStateAllocations {
    pub ticks: u64,
    pub counts: AllocationCounts,
}

/// What the loop counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LoopCounters {
    pub ticks: u64,
    pub missed_deadlines: u64,
    pub late_wakes: u64,
    pub setpoints_sent: u64,
    pub setpoints_refused_by_backend: u64,
    pub feedback_received: u64,
    pub send_errors: u64,
    pub guard_trips: u64,
    pub telemetry_dropped: u64,
}

/// What the loop measured and counted.
#[derive(Debug, Clone)]
pub struct LoopReport {
    /// `None` when the pooling allocator is not this process's global allocator.
    pub steady_state_allocations: Option<SteadyStateAllocations>,
    pub histograms: LatencyHistograms,
    pub counters: LoopCounters,
    pub rt: RtReport,
    pub final_stance: Stance,
    pub final_q: JointVector,
    /// Every end's latches on every base, for `summary.json`.
    pub latch_trend: LatchTrend,
}

/// Opens the loop's ports, waits for the backend, then runs until `shutdown`
/// is set and the arm is at rest.
pub fn run(
    config: &DaemonConfig,
    handoff: &Handoff,
    telemetry: TelemetrySender,
    shutdown: &AtomicBool,
) -> Result<LoopReport, LoopError> {
    crate::config::rate_bound::check_rate("rate", config.rate_hz)?;
    let ports_err = |source: OpenError| LoopError::Ports {
        instance: config.instance.clone(),
        source,
    };
    // The pool first, so that what iceoryx2 keeps per connection comes from it and a
    // connection dropped later (a lost backend) is not freed to the system allocator.
    let pool = rt_allocator::serve_this_thread_from_pool(POOL_BLOCKS);
    let node = Node::open_named(&config.instance, "armd").map_err(ports_err)?;
    let setpoints = TopicPublisher::<Setpoint>::open(&node).map_err(ports_err)?;
    let feedback = TopicSubscriber::<Feedback>::open(&node).map_err(ports_err)?;

    let first = wait_for_backend(config, &feedback, shutdown)?;
    let q0 = JointVector::from_column_slice(&first.q);
    let stance = adopt_backend(config, handoff, &first, &q0)?;
    let dt = 1.0 / config.rate_hz;
    let mut machine = StepMachine::new(&config.model, &config.world, config.tuning, dt, stance, q0);
    let mut state = LoopState::new(config, first);
    let rt = rt_settings::apply(&config.rt);
    if config.log_events {
        eprintln!("armd: {}", rt.line());
    }
    let mut counts_at_warmup = None;
    let period_ns = (1e9 / config.rate_hz).round() as u64;
    let mut clock = DeadlineClock::new(period_ns, monotonic_ns());
    let mut stopping_for_shutdown = false;

    loop {
        let wake = clock.wait();
        state
            .histograms
            .record(Figure::WakeLatency, wake.latency_ns());
        state.ticks += 1;
        if state.ticks == WARMUP_TICKS {
            counts_at_warmup = pool.map(|p| p.counts());
        }

        if shutdown.load(Ordering::Relaxed) && !stopping_for_shutdown {
            stopping_for_shutdown = true;
            machine.abort(Abort::shutdown());
        }
        state.take_requests(&feedback, handoff, &mut machine, stopping_for_shutdown);
        let out = state.advance(handoff, &mut machine, dt);

        let ready_ns = monotonic_ns();
        state
            .histograms
            .record(Figure::TickCompute, ready_ns.saturating_sub(wake.woke_ns));
        let sent_ns = state.publish(&setpoints, &machine, ready_ns);
        state.hand_off(
            &telemetry,
            handoff,
            &machine,
            &wake,
            dt,
            clock.missed_deadlines(),
        );
        if let Some(end) = out.finished {
            state.finish_goal(handoff, end);
        }

        let until = clock
            .next_deadline_ns()
            .saturating_sub(period_ns / FEEDBACK_WAIT_END_DIVISOR);
        state.await_feedback(&feedback, handoff, &mut machine, sent_ns, until);

        if stopping_for_shutdown && !machine.is_busy() {
            break;
        }
    }

    let steady_state_allocations = match (pool, counts_at_warmup) {
        (Some(p), Some(at_warmup)) => Some(SteadyStateAllocations {
            ticks: state.ticks - WARMUP_TICKS,
            counts: p.counts().since(&at_warmup),
        }),
        _ => None,
    };
    handoff.loop_finished.store(true, Ordering::Release);
    Ok(state.report(&clock, &telemetry, rt, &machine, steady_state_allocations))
}

/// The backend's first feedback taken as the arm's state: its arm and world must be the
/// daemon's, and its latched bases (with the roll an earlier daemon of this instance
/// recorded while this backend ran, if any) give the stance.
fn adopt_backend(
    config: &DaemonConfig,
    handoff: &Handoff,
    first: &Feedback,
    q0: &JointVector,
) -> Result<Stance, LoopError> {
    if let Some(differs) = config
        .fingerprints()
        .mismatch(&SetupFingerprints::of_feedback(first))
    {
        return Err(LoopError::SetupMismatch {
            instance: config.instance.clone(),
            differs,
        });
    }
    // The arm is where the backend says: a restarted daemon takes it from there (with
    // the roll an earlier daemon recorded while this backend ran).
    let remembered = config
        .remembered_stance
        .and_then(|r| r.valid_for(first.backend_incarnation, &config.fingerprints()));
    if let (Some(record), Some(_)) = (config.remembered_stance, remembered) {
        handoff
            .stance_record_unix_s
            .store(record.written_unix_s, Ordering::Relaxed);
        if config.log_events {
            eprintln!("armd: {}", record.adoption());
        }
    }
    latched_bases_of(&config.world, first.latched_base)
        .and_then(|latched| {
            Stance::from_backend(
                &config.world,
                &Chain::new(&config.model, ArmEnd::End0),
                latched,
                q0,
                remembered,
            )
        })
        .map_err(|source| LoopError::Adopt {
            instance: config.instance.clone(),
            bases: first.latched_base,
            source,
        })
}

impl LoopState {
    /// What came in since the last tick, in order: a stop, the feedback, supervision's
    /// verdict, emergency stops, a reset, a new goal.
    fn take_requests(
        &mut self,
        feedback: &TopicSubscriber<Feedback>,
        handoff: &Handoff,
        machine: &mut StepMachine,
        stopping_for_shutdown: bool,
    ) {
        if handoff.stop_requested.swap(false, Ordering::AcqRel) {
            machine.request_stop();
        }
        self.take_feedback(feedback, handoff, machine, None);
        let action = self.supervisor.on_tick(monotonic_ns());
        self.act(action, machine, handoff);
        self.emergency_stop_requests(handoff, machine);
        if handoff.reset_requested.swap(false, Ordering::AcqRel) {
            self.reset(handoff, machine);
        }
        if let Some(goal) = handoff.goals.pop() {
            self.start_goal(
                machine,
                handoff,
                goal.goal_id,
                goal.plan,
                stopping_for_shutdown,
            );
        }
    }

    /// A reset: of the emergency stop, else of the backend's own fault (its setpoints
    /// carry the request), else of the daemon's fault.
    fn reset(&mut self, handoff: &Handoff, machine: &mut StepMachine) {
        let measured = self.view.q;
        if self.reset_emergency_stop(handoff, machine) {
            // The stop is cleared (or refused); its reset went to the backend too.
        } else if self.supervisor.reset_goes_to_backend() {
            self.reset_seq = self.reset_seq.wrapping_add(1);
        } else if self.supervisor.reset(&machine.setpoint().q, &measured) {
            handoff.push_event(LoopEvent::FaultCleared);
        }
    }

    /// The machine's tick on the feedback's age, then a jog and the emergency stop on
    /// its setpoint; IK time and guard trips counted.
    fn advance(&mut self, handoff: &Handoff, machine: &mut StepMachine, dt: f64) -> TickOutput {
        let feedback_age_ns = self.supervisor.feedback_age_ns(monotonic_ns());
        let out = machine.tick_aged(&self.view, feedback_age_ns);
        self.jog(handoff, machine, dt);
        self.estop
            .after_tick(machine, self.view.latched, &self.view.q);
        self.report_estop(handoff);
        if out.ik_ns > 0 {
            self.histograms.record(Figure::Ik, out.ik_ns);
        }
        self.guard_trips += out.guard_tripped as u64;
        out
    }

    /// What the loop did, once it has stopped.
    fn report(
        self,
        clock: &DeadlineClock,
        telemetry: &TelemetrySender,
        rt: RtReport,
        machine: &StepMachine,
        steady_state_allocations: Option<SteadyStateAllocations>,
    ) -> LoopReport {
        let state = self;
        LoopReport {
            steady_state_allocations,
            histograms: state.histograms,
            counters: LoopCounters {
                ticks: state.ticks,
                missed_deadlines: clock.missed_deadlines(),
                late_wakes: clock.late_wakes(),
                setpoints_sent: state.seq,
                setpoints_refused_by_backend: state.refused,
                feedback_received: state.feedback_received,
                send_errors: state.send_errors,
                guard_trips: state.guard_trips,
                telemetry_dropped: telemetry.dropped(),
            },
            rt,
            final_stance: machine.stance(),
            final_q: machine.setpoint().q,
            latch_trend: state.latch_trend,
        }
    }
}

fn wait_for_backend(
    config: &DaemonConfig,
    feedback: &TopicSubscriber<Feedback>,
    shutdown: &AtomicBool,
) -> Result<Feedback, LoopError> {
    let start = monotonic_ns();
    let limit_ns = config.startup_timeout.as_nanos() as u64;
    loop {
        if let Ok(Some(fb)) = feedback.wait_latest(Duration::from_millis(50)) {
            return Ok(fb);
        }
        let waited = monotonic_ns() - start;
        if waited >= limit_ns || shutdown.load(Ordering::Relaxed) {
            return Err(LoopError::NoBackend {
                instance: config.instance.clone(),
                waited_s: waited as f64 * 1e-9,
            });
        }
    }
}

/// Everything the loop keeps between ticks.
struct LoopState {
    histograms: LatencyHistograms,
    view: FeedbackView,
    last_feedback: Feedback,
    supervisor: Supervisor,
    /// The fault last reported, so that each is said once.
    reported_fault: Option<ActiveFault>,
    /// The emergency stop, and its state last reported.
    estop: EmergencyStop,
    reported_estop: EmergencyStop,
    jogger: Jogger,
    latch_trend: LatchTrend,
    incarnation: u64,
    fingerprints: SetupFingerprints,
    chains: [Chain; 2],
    world: World,
    seq: u64,
    /// The user's resets sent to the backend (in every setpoint, wrapping).
    reset_seq: u16,
    ticks: u64,
    refused: u64,
    feedback_received: u64,
    send_errors: u64,
    guard_trips: u64,
}

impl LoopState {
    fn new(config: &DaemonConfig, first: Feedback) -> LoopState {
        LoopState {
            histograms: LatencyHistograms::new(),
            view: FeedbackView::of(&first),
            last_feedback: first,
            supervisor: Supervisor::new(
                &config.model,
                &config.world,
                config.feedback_timeout_s,
                config.fingerprints(),
                &first,
                monotonic_ns(),
            ),
            reported_fault: None,
            estop: EmergencyStop::default(),
            reported_estop: EmergencyStop::default(),
            jogger: Jogger::new(&config.model),
            latch_trend: LatchTrend::new(&config.world),
            incarnation: config.incarnation,
            fingerprints: config.fingerprints(),
            chains: [
                Chain::new(&config.model, ArmEnd::End0),
                Chain::new(&config.model, ArmEnd::End1),
            ],
            world: config.world.clone(),
            seq: 0,
            reset_seq: 0,
            ticks: 0,
            refused: 0,
            feedback_received: 0,
            send_errors: 0,
            guard_trips: 0,
        }
    }

    fn start_goal(
        &mut self,
        machine: &mut StepMachine,
        handoff: &Handoff,
        goal_id: u64,
        plan: inchworm_planner::step_plan::WalkPlan,
        shutting_down: bool,
    ) {
        let refusal = if shutting_down {
            Some(Abort::shutdown())
        } else if let Some(why) = self.estop.goal_refusal() {
            Some(why)
        } else if self.jogger.active() {
            Some(Abort::busy_jogging())
        } else if let Some(why) = self.supervisor.refusal() {
            Some(why)
        } else {
            match machine.start(goal_id, plan) {
                Ok(()) => None,
                Err(StartRefusal::Busy) => Some(Abort::busy()),
                Err(StartRefusal::StanceChanged) => Some(Abort::stance_changed()),
            }
        };
        match refusal {
            None => handoff.push_event(LoopEvent::GoalStarted { goal_id }),
            Some(abort) => {
                handoff.push_event(LoopEvent::GoalFinished(GoalEnd {
                    goal_id,
                    outcome: OutcomeCode::Rejected,
                    abort,
                }));
                if !machine.is_busy() {
                    handoff.goal_busy.store(false, Ordering::Release);
                }
            }
        }
    }

    /// `estop`, the backend's emergency-stop input, and `estop --release`.
    fn emergency_stop_requests(&mut self, handoff: &Handoff, machine: &mut StepMachine) {
        if handoff.estop_requested.swap(false, Ordering::AcqRel) {
            self.jogger.cancel();
            self.estop.engage(EmergencyStopSource::Command, machine);
        }
        let input = self.last_feedback.estop_input != 0;
        if input {
            self.jogger.cancel();
            self.estop
                .engage(EmergencyStopSource::BackendInput, machine);
        }
        if handoff
            .estop_release_requested
            .swap(false, Ordering::AcqRel)
        {
            // Refused (still stopping, input pressed): the command thread has said so.
            let _ = self.estop.release(input);
        }
    }

    /// `reset` while an emergency stop is engaged: a released stop is cleared (the brakes
    /// come off, the arm holds from where it is measured, the backend gets the reset as
    /// for a fault of its own); an unreleased one refuses it. `false` when no stop is
    /// engaged: the reset is a fault's.
    fn reset_emergency_stop(&mut self, handoff: &Handoff, machine: &mut StepMachine) -> bool {
        match self.estop.reset() {
            Ok(EstopReset::NotEngaged) => false,
            Err(_) => true,
            Ok(EstopReset::Cleared) => {
                self.reset_seq = self.reset_seq.wrapping_add(1);
                let measured = self.view.q;
                let _ = self.supervisor.reset(&measured, &measured);
                let stance = self
                    .supervisor
                    .with_reported_swing(machine.stance(), &self.last_feedback);
                if let Some(end) = machine.hold_at(
                    stance,
                    measured,
                    JointVector::zeros(),
                    Abort::emergency_stop_reset(),
                ) {
                    self.finish_goal(handoff, end);
                }
                true
            }
        }
    }

    /// Takes the jog commands that came, and runs the jog's tick after the machine's:
    /// the setpoint is the jog's while one runs (only with no goal, the machine idle, no
    /// fault and no emergency stop; otherwise it decelerates to a hold). No allocation:
    /// a collision check the jog no longer needs goes back to the command thread.
    fn jog(&mut self, handoff: &Handoff, machine: &mut StepMachine, dt: f64) {
        let now = monotonic_ns();
        while let Some(mut order) = handoff.jogs.pop() {
            let refused = machine.is_busy() || self.estop.engaged();
            let spent = if refused {
                order.check.take()
            } else {
                self.jogger.take(order, now, &self.world)
            };
            if let Some(check) = spent {
                if let Err(check) = handoff.jog_checks_spent.push(check) {
                    // Never reached: the command thread sends one check per stance and
                    // frees what comes back every 2 ms. Kept rather than freed here.
                    std::mem::forget(check);
                }
            }
        }
        if self.estop.engaged() {
            self.jogger.cancel();
            return;
        }
        if self.supervisor.fault().is_some() || !self.supervisor.alive() {
            self.jogger.halt();
        }
        if let Some(s) = self
            .jogger
            .tick(now, machine.setpoint(), &machine.stance(), dt)
        {
            if !machine.jog_to(s) {
                self.jogger.cancel();
            }
        }
    }

    /// Why the newest jog stopped early, for a person.
    fn jog_stop_text(&self) -> Reason {
        match self.jogger.stopped() {
            None => Reason::empty(),
            Some(JogStop::JointLimit { joint }) => {
                reason!("joint {} at its limit", joint + 1)
            }
            Some(JogStop::Contact(c)) => match c.obstacle {
                inchworm_kinematics::Obstacle::Solid(i) => reason!(
                    "link {} would come within the margin of solid `{}`",
                    c.link,
                    self.world.solids.get(i).map_or("?", |s| s.name.as_str())
                ),
                inchworm_kinematics::Obstacle::Link(l) => {
                    reason!("link {} would come within the margin of link {}", c.link, l)
                }
            },
            Some(JogStop::StanceChanged) => reason!("the arm no longer stands as the jog began"),
            Some(JogStop::NoCheck) => reason!("no collision check for this stance yet"),
            Some(JogStop::Halted) => reason!("a fault or a lost backend halted it"),
        }
    }

    /// Says each change of the emergency stop once.
    fn report_estop(&mut self, handoff: &Handoff) {
        if self.estop != self.reported_estop {
            self.reported_estop = self.estop;
            handoff.push_event(LoopEvent::EmergencyStop {
                state: self.estop.state(),
                source: self.estop.source(),
            });
        }
    }

    fn finish_goal(&mut self, handoff: &Handoff, end: GoalEnd) {
        handoff.push_event(LoopEvent::GoalFinished(end));
        handoff.goal_busy.store(false, Ordering::Release);
    }

    /// Drains the feedback buffer (non-blocking). `true` when the awaited setpoint's
    /// feedback was among it.
    fn take_feedback(
        &mut self,
        feedback: &TopicSubscriber<Feedback>,
        handoff: &Handoff,
        machine: &mut StepMachine,
        awaited: Option<AwaitedFeedback>,
    ) -> bool {
        let mut answered = false;
        while let Ok(Some(fb)) = feedback.try_recv() {
            answered |= awaited.is_some_and(|a| fb.seq == a.seq);
            self.accept_feedback(fb, handoff, awaited);
            let action = self.supervisor.on_feedback(
                &fb,
                monotonic_ns(),
                machine.stance(),
                &machine.setpoint().q,
                GoalActivity::of(machine.is_busy()),
            );
            self.act(action, machine, handoff);
        }
        answered
    }

    /// Carries out what supervision decided, and reports a new fault once.
    fn act(&mut self, action: Action, machine: &mut StepMachine, handoff: &Handoff) {
        match action {
            Action::Nothing => {}
            Action::Abort(abort) => machine.abort(abort),
            Action::HoldAt {
                stance,
                q,
                qd,
                abort,
            } => {
                if let Some(end) = machine.hold_at(stance, q, qd, abort) {
                    self.finish_goal(handoff, end);
                }
            }
        }
        let fault = self.supervisor.fault();
        if fault != self.reported_fault {
            if let Some(f) = fault {
                handoff.push_event(LoopEvent::Fault {
                    reason: reason!("{}: {}", f.kind.name(), f.detail),
                });
            }
            self.reported_fault = fault;
        }
    }

    fn accept_feedback(
        &mut self,
        fb: Feedback,
        handoff: &Handoff,
        awaited: Option<AwaitedFeedback>,
    ) {
        let now = monotonic_ns();
        if fb.seq != 0 {
            self.histograms.record(
                Figure::SetpointOneWay,
                fb.received_ns.saturating_sub(fb.setpoint_sent_ns),
            );
            if fb.received_ns != 0 && fb.sent_ns >= fb.received_ns {
                self.histograms
                    .record(Figure::BackendTick, fb.sent_ns - fb.received_ns);
            }
        }
        if let Some(AwaitedFeedback { seq, sent_ns }) = awaited {
            if fb.seq == seq {
                self.histograms
                    .record(Figure::RoundTrip, now.saturating_sub(sent_ns));
            }
        }
        // A stale refusal is the new backend's answer to setpoints sent before this loop
        // saw it (resync holds at once): counted, not a fault.
        if fb.seq != 0 && fb.verdict() != Ok(SetpointVerdict::Applied) {
            self.refused += 1;
            if fb.verdict() != Ok(SetpointVerdict::RejectedStale) {
                handoff.push_event(LoopEvent::Fault {
                    reason: reason!("backend refused setpoint {}: {:?}", fb.seq, fb.verdict()),
                });
            }
        }
        for end in 0..2 {
            let was = self.last_feedback.is_latched(end);
            let is = fb.is_latched(end);
            if is && !was {
                handoff.push_event(LoopEvent::Latched {
                    end,
                    base: fb.latched_base[end],
                });
            } else if was && !is {
                handoff.push_event(LoopEvent::Unlatched { end });
            }
        }
        self.feedback_received += 1;
        self.last_feedback = fb;
        self.view = FeedbackView::of(&fb);
    }

    /// Sleeps until the feedback of the setpoint just sent (`self.seq`, sent at `sent_ns`)
    /// has been taken, or until `until_ns`, and only while the backend answers at all (a
    /// lost backend is not waited for). Woken by the backend's notify, never by a poll
    /// interval; takes every feedback that arrives meanwhile.
    fn await_feedback(
        &mut self,
        feedback: &TopicSubscriber<Feedback>,
        handoff: &Handoff,
        machine: &mut StepMachine,
        sent_ns: u64,
        until_ns: u64,
    ) {
        let Some(ready) = feedback.ready_descriptor() else {
            return;
        };
        while self.supervisor.alive() {
            // Cleared before looking, so a notify that comes after the look wakes the wait.
            let _ = feedback.clear_ready();
            let awaited = AwaitedFeedback {
                seq: self.seq,
                sent_ns,
            };
            if self.take_feedback(feedback, handoff, machine, Some(awaited)) {
                return;
            }
            match wait_ready_until(ready, until_ns) {
                Woke::Ready => {}
                Woke::Deadline | Woke::Failed(_) => return,
            }
        }
    }

    /// Sends the tick's setpoint and notifies the backend; records the publish (from
    /// `ready_ns`, the setpoint computed, to sent) and the notify. Returns when it was sent.
    fn publish(
        &mut self,
        setpoints: &TopicPublisher<Setpoint>,
        machine: &StepMachine,
        ready_ns: u64,
    ) -> u64 {
        self.seq += 1;
        let s = machine.setpoint();
        let sent_ns = monotonic_ns();
        let mut sp = Setpoint::new(
            self.seq,
            sent_ns,
            s.q.into(),
            s.qd.into(),
            s.qdd.into(),
            machine.magnet_on(),
        );
        sp.daemon_incarnation = self.incarnation;
        sp.backend_incarnation = self.supervisor.incarnation();
        sp.reset_seq = self.reset_seq;
        sp.brakes = self.estop.brakes() as u8;
        sp.setup_fingerprint = self.fingerprints.setup;
        sp.arm_fingerprint = self.fingerprints.arm;
        sp.world_fingerprint = self.fingerprints.world;
        if setpoints.send(&sp).is_err() {
            self.send_errors += 1;
        }
        let published_ns = monotonic_ns();
        self.histograms
            .record(Figure::Publish, published_ns.saturating_sub(ready_ns));
        // A failed wake-up is not a failed send: the backend sees the sample at its next
        // look (as `send_and_notify` does).
        let _ = setpoints.notify();
        self.histograms
            .record(Figure::Notify, monotonic_ns().saturating_sub(published_ns));
        sent_ns
    }

    /// Queues the tick's telemetry record and status snapshot (lock-free, never blocking)
    /// and records how long that took.
    fn hand_off(
        &mut self,
        telemetry: &TelemetrySender,
        handoff: &Handoff,
        machine: &StepMachine,
        wake: &Wake,
        dt: f64,
        missed_deadlines: u64,
    ) {
        let start = monotonic_ns();
        self.latch_trend.observe(&machine.latch_health());
        self.record_telemetry(telemetry, machine, wake, dt);
        let _ = handoff
            .snapshots
            .force_push(self.snapshot(machine, missed_deadlines));
        self.histograms.record(
            Figure::TelemetryHandoff,
            monotonic_ns().saturating_sub(start),
        );
    }

    fn end_poses(&self, stance: &Stance, q: &JointVector) -> [Pose; 2] {
        let root = stance.root_in_world(&self.world);
        let tip = root * self.chains[stance.support.index()].fk(q);
        let mut poses = [root, root];
        poses[stance.swing().index()] = tip;
        poses
    }

    fn record_telemetry(
        &self,
        telemetry: &TelemetrySender,
        machine: &StepMachine,
        wake: &Wake,
        dt: f64,
    ) {
        let stance = machine.stance();
        let q_measured = self.view.q;
        let poses = self.end_poses(&stance, &q_measured);
        let mut end_position = [[0.0; 3]; 2];
        let mut end_axis = [[0.0; 3]; 2];
        let mut end_orientation = [[0.0; 4]; 2];
        for end in [ArmEnd::End0, ArmEnd::End1] {
            let p = poses[end.index()];
            let facing = p * end.latch_offset().inverse();
            let axis = facing.rotation * nalgebra::Vector3::z();
            end_position[end.index()] = [p.translation.x, p.translation.y, p.translation.z];
            end_axis[end.index()] = [axis.x, axis.y, axis.z];
            let r = p.rotation;
            end_orientation[end.index()] = [r.w, r.i, r.j, r.k];
        }
        telemetry.send(TelemetryRecord {
            tick: self.seq,
            wall_ns: wake.woke_ns,
            t_s: self.seq as f64 * dt,
            phase: machine.phase_code() as u8,
            support_end: stance.support.index() as u8,
            q_set: machine.setpoint().q.into(),
            q_measured: q_measured.into(),
            qd_measured: self.last_feedback.qd,
            effort: self.last_feedback.effort,
            end_position,
            end_axis,
            end_orientation,
            magnet_on: machine.magnet_on(),
            latched: self.view.latched,
            wake_latency_ns: wake.latency_ns(),
            fault: self.supervisor.fault().map_or(0, |f| f.kind as u8),
            estop: self.estop.state() as u8,
            brakes: self.estop.brakes(),
            brakes_engaged: self.last_feedback.brakes_engaged != 0,
            jog: self.jogger.active(),
            coil_current_ma: self.view.coil_current_ma,
            hold_pull_m: machine.hold_pull_m(),
        });
    }

    fn snapshot(&self, machine: &StepMachine, missed_deadlines: u64) -> LoopSnapshot {
        let (done, total) = machine.steps();
        LoopSnapshot {
            tick: self.ticks,
            phase: machine.phase_code(),
            stance: machine.stance(),
            latched: self.view.latched,
            latched_base: self.last_feedback.latched_base,
            magnet_on: machine.magnet_on(),
            q: machine.setpoint().q,
            goal_id: machine.goal_id(),
            steps_done: done as u8,
            steps_total: total as u8,
            step_progress: machine.step_progress(),
            target_base: machine.target_base(),
            missed_deadlines,
            q_measured: self.view.q,
            backend_alive: self.supervisor.alive(),
            feedback_age_ns: self.supervisor.feedback_age_ns(monotonic_ns()),
            backend_incarnation: self.supervisor.incarnation(),
            fault: self.supervisor.fault(),
            drives: self.last_feedback.drives,
            estop: self.estop.state(),
            estop_source: self.estop.source(),
            brakes_engaged: self.last_feedback.brakes_engaged != 0,
            estop_input: self.last_feedback.estop_input != 0,
            jog_active: self.jogger.active(),
            jog_stop: self.jog_stop_text(),
            jog_commands: self.jogger.commands(),
            jog_latency: self.jogger.latency(),
            latch_health: machine.latch_health(),
        }
    }
}
