//! The command thread: serves requests (step, walk, stop), has goals planned
//! on the planning worker and hands them to the loop, publishes status and
//! events. A goal's request is held while the worker plans it and answered
//! when the plan is done, so status and events go on every 10 ms meanwhile;
//! a stop ends the plan (`aborted: stopped by request`), and another goal is
//! refused `busy` as while one runs. Everything here may allocate and block;
//! the loop never waits for it.
use crate::config::DaemonConfig;
use crate::r#loop::abort::Abort;
use crate::r#loop::emergency_stop;
use crate::r#loop::goals_and_state::{GoalHandoff, Handoff, LoopEvent, LoopSnapshot};
use crate::r#loop::jog::{JogFrame, JogKind, JogOrder};
use crate::r#loop::step_machine::GoalEnd;
use crate::records::sequence_record;
use crate::records::stance_record::{self, StanceRecord};
use crate::service::planning_worker::{PlanRequest, PlanningWorker};
use crate::service::sequence_runner::SequenceRunner;
use crate::service::systemd_notify::Notifier;
use inchworm_planner::sequence::Sequence;
use inchworm_planner::step_plan::{PlanError, Planner, WalkPlan};
use inchworm_protocol::{
    goal_id, AbortCause, Answer, Command, CommandKind, CommandResponse, DaemonEvent, DaemonFault,
    EmergencyStopSource, EmergencyStopState, EventNotifier, HeldRequest, JogFrameCode, Name, Node,
    OpenError, OutcomeCode, PhaseCode, Reason, Status, TopicPublisher, PROTOCOL_VERSION,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use thiserror::Error;

/// How often status is published.
const STATUS_PERIOD: Duration = Duration::from_millis(10);

/// Why the command thread could not start.
#[derive(Debug, Error)]
pub enum CommandError {
    #[error("cannot open the command thread's ports on instance `{instance}`: {source}")]
    Ports {
        instance: String,
        #[source]
        source: OpenError,
    },
    #[error("cannot start the planning worker thread: {0}")]
    Worker(#[source] std::io::Error),
}

/// A goal being planned on the worker.
struct Planning {
    kind: CommandKind,
    /// The bases as sent, for the log.
    names: String,
    /// Where the plan starts.
    stance: inchworm_planner::stance::Stance,
    /// The client's request, answered when the plan is done.
    request: Option<HeldRequest>,
    /// A stop came while it was planned: the goal ends `aborted: stopped by request`.
    stopped: bool,
    /// An entry of the running sequence (no client waits on it).
    from_sequence: bool,
}

/// Runs until the loop has finished. Errors opening ports are returned at once.
pub fn run(
    config: &DaemonConfig,
    handoff: &Handoff,
    shutdown: &AtomicBool,
) -> Result<(), CommandError> {
    let ports = |source: OpenError| CommandError::Ports {
        instance: config.instance.clone(),
        source,
    };
    let node = Node::open_named(&config.instance, "armd-commands").map_err(ports)?;
    let server = inchworm_protocol::CommandServer::open(&node).map_err(ports)?;
    let status_pub = TopicPublisher::<Status>::open(&node).map_err(ports)?;
    let notifier = EventNotifier::open(&node).map_err(ports)?;
    let mut service = CommandService {
        config,
        handoff,
        latest: None,
        goals_issued: 0,
        last_end: None,
        shutdown,
        output_fault_reported: false,
        rate_warned: false,
        recorded: None,
        record_failed: false,
        worker: PlanningWorker::start(config).map_err(CommandError::Worker)?,
        planning: None,
        jog_check_stance: None,
        own_events: Vec::new(),
        sequences: remembered_sequence(config),
    };
    service.take_sequence_record();
    let mut systemd = Notifier::from_env(config.rate_hz);
    let mut stopping_told = false;
    // Statuses go out on a 10 ms grid, not 10 ms after the last one: this thread wakes
    // every 2 ms at most, so "10 ms since the last" came out at 12 to 16 ms (62 a second).
    let mut next_status = Instant::now();
    while !handoff.loop_finished.load(Ordering::Acquire) {
        let _ = server.wait_for_requests(Duration::from_millis(2));
        service.refresh();
        if let Some(s) = &service.latest {
            systemd.observe(s);
        }
        if !stopping_told && shutdown.load(Ordering::Acquire) {
            stopping_told = true;
            systemd.stopping();
        }
        if let Ok(held) = server.serve_pending_or_hold(|cmd| service.handle(cmd)) {
            service.hold(held);
        }
        service.answer_finished_plan();
        service.run_sequence();
        for event in service.drain_events() {
            let _ = notifier.notify(event);
        }
        service.warn_of_missed_rate();
        if service.output_fault_is_new() {
            let _ = notifier.notify(DaemonEvent::Fault);
        }
        let now = Instant::now();
        if now >= next_status {
            if let Some(status) = service.status() {
                if status_pub.send(&status).is_ok() {
                    let _ = notifier.notify(DaemonEvent::StatusUpdated);
                }
            }
            next_status += STATUS_PERIOD;
            // After a stall, one status now and the grid from here: no burst to catch up.
            if next_status <= now {
                next_status = now + STATUS_PERIOD;
            }
        }
    }
    // Last words: a plan under way is refused, then the final status and any events
    // still queued.
    service.end_planning(Abort::shutdown());
    service.refresh();
    for event in service.drain_events() {
        let _ = notifier.notify(event);
    }
    if let Some(status) = service.status() {
        let _ = status_pub.send(&status);
        let _ = notifier.notify(DaemonEvent::StatusUpdated);
    }
    Ok(())
}

struct CommandService<'a> {
    config: &'a DaemonConfig,
    handoff: &'a Handoff,
    latest: Option<LoopSnapshot>,
    /// Goals accepted so far; ids come from [`goal_id`] with this daemon's incarnation.
    goals_issued: u32,
    last_end: Option<GoalEnd>,
    shutdown: &'a AtomicBool,
    output_fault_reported: bool,
    rate_warned: bool,
    /// The stance record last written (`stance_record`).
    recorded: Option<StanceRecord>,
    record_failed: bool,
    worker: PlanningWorker,
    planning: Option<Planning>,
    /// The stance whose collision check the loop was last given for jogs.
    jog_check_stance: Option<inchworm_planner::stance::Stance>,
    /// Events of this thread's own (a goal stopped while it was planned).
    own_events: Vec<DaemonEvent>,
    /// The daemon's run of a sequence (`sequence_runner`).
    sequences: SequenceRunner,
}

impl CommandService<'_> {
    fn refresh(&mut self) {
        if let Some(s) = self.handoff.latest_snapshot() {
            self.latest = Some(s);
            self.record_stance(&s);
        }
    }

    /// Writes the stance record when the stance (or the backend) changed.
    fn record_stance(&mut self, s: &LoopSnapshot) {
        if !self.config.record_stance || s.backend_incarnation == 0 {
            return;
        }
        // The machine keeps a step's starting stance until the step ends; what stands is
        // what the backend reports latched.
        let mut stance = s.stance;
        if !s.latched[stance.swing().index()] {
            stance.swing_base = None;
        }
        let record = StanceRecord::of(stance, s.backend_incarnation, &self.config.fingerprints());
        if self.recorded == Some(record) {
            return;
        }
        match stance_record::write(&self.config.instance, &record) {
            Ok(()) => self.recorded = Some(record),
            Err(e) if !self.record_failed => {
                self.record_failed = true;
                if self.config.log_events {
                    eprintln!(
                        "armd: cannot write the stance record {}: {e}; a daemon that replaces this one may not take back an arm standing on one end",
                        stance_record::path(&self.config.instance).display()
                    );
                }
            }
            Err(_) => {}
        }
    }

    /// True once, when the telemetry writer has first failed; logs it.
    fn output_fault_is_new(&mut self) -> bool {
        let Some(reason) = self.handoff.output.first_error() else {
            return false;
        };
        if self.output_fault_reported {
            return false;
        }
        self.output_fault_reported = true;
        if self.config.log_events {
            eprintln!(
                "armd: fault: {reason}; the loop goes on, records that cannot be written are counted"
            );
        }
        true
    }

    /// After the first second of ticks, warns once if the machine misses the rate.
    fn warn_of_missed_rate(&mut self) {
        let Some(s) = self.latest else { return };
        if self.rate_warned || (s.tick as f64) < self.config.rate_hz {
            return;
        }
        self.rate_warned = true;
        if let Some(warning) = crate::config::rate_bound::missed_rate_warning(
            self.config.rate_hz,
            s.tick,
            s.missed_deadlines,
        ) {
            if self.config.log_events {
                eprintln!("armd: {warning}");
            }
        }
    }

    fn planner(&self) -> Planner<'_> {
        Planner {
            model: &self.config.model,
            world: &self.config.world,
            tuning: &self.config.tuning,
            dt: 1.0 / self.config.rate_hz,
        }
    }

    /// Answers `cmd` now, or hands its goal to the planning worker (the answer
    /// comes when the plan is done).
    fn handle(&mut self, cmd: &Command) -> Answer {
        if cmd.version != PROTOCOL_VERSION {
            return Answer::Now(Abort::version_unsupported(cmd.version).response());
        }
        let Some(kind) = cmd.kind() else {
            return Answer::Now(
                Abort::malformed(format_args!("unknown kind {}", cmd.kind)).response(),
            );
        };
        if kind == CommandKind::Stop {
            self.handoff.stop_requested.store(true, Ordering::Release);
            if let Some(p) = &mut self.planning {
                p.stopped = true;
                self.worker.stop();
            }
            self.sequences.stop();
            return Answer::Now(CommandResponse::accepted(0));
        }
        if kind == CommandKind::Proceed {
            return Answer::Now(match self.sequences.proceed() {
                Ok(()) => CommandResponse::accepted(self.sequences.status().id),
                Err(refusal) => refusal.response(),
            });
        }
        if kind == CommandKind::Reset {
            return Answer::Now(self.reset());
        }
        if matches!(
            kind,
            CommandKind::EmergencyStop | CommandKind::EmergencyStopRelease
        ) {
            return Answer::Now(self.emergency_stop(kind));
        }
        if matches!(kind, CommandKind::JogJoint | CommandKind::JogCartesian) {
            return Answer::Now(self.jog(cmd, kind));
        }
        if self.shutdown.load(Ordering::Relaxed) {
            return Answer::Now(Abort::shutdown().response());
        }
        if self.sequences.is_active() {
            let s = self.sequences.status();
            return Answer::Now(Abort::busy_with_sequence(s.entry, s.entries).response());
        }
        if kind == CommandKind::SequenceRun {
            return Answer::Now(self.accept_sequence(cmd));
        }
        let names = cmd.base_names();
        let count_ok = match kind {
            CommandKind::Step => names.len() == 1,
            _ => !names.is_empty(),
        };
        if !count_ok {
            return Answer::Now(
                Abort::malformed(format_args!(
                    "{} takes {} base name(s), got {}",
                    kind.name(),
                    if kind == CommandKind::Step {
                        "1"
                    } else {
                        "1 or more"
                    },
                    names.len()
                ))
                .response(),
            );
        }
        let resolve = |planner: &Planner| {
            names
                .iter()
                .map(|name| planner.resolve(name.as_str()))
                .collect::<Result<Vec<usize>, PlanError>>()
                .map_err(|e| Box::new(Abort::bad_request(e)))
        };
        match self.start_goal(kind, resolve, false) {
            Ok(()) => Answer::Later,
            Err(refusal) => Answer::Now(refusal.response()),
        }
    }

    /// The one gate of a goal, a client's or a sequence entry's: refused unless the
    /// arm is ready for one (busy before anything else, as while a goal runs); then
    /// its bases (`targets`, resolved by the planner); then handed to the planning
    /// worker (the answer comes when the plan is done).
    fn start_goal(
        &mut self,
        kind: CommandKind,
        targets: impl FnOnce(&Planner) -> Result<Vec<usize>, Box<Abort>>,
        from_sequence: bool,
    ) -> Result<(), Box<Abort>> {
        if self.planning.is_some() {
            return Err(Box::new(Abort::busy_with_goal()));
        }
        let snapshot = self.ready_for_goal()?;
        let targets = targets(&self.planner())?;
        let names = targets
            .iter()
            .map(|&b| self.base_name(b as i32))
            .collect::<Vec<_>>()
            .join(" ");
        let request = PlanRequest {
            stance: snapshot.stance,
            q: snapshot.q,
            targets,
        };
        if let Err(e) = self.worker.plan(request) {
            return Err(Box::new(Abort::plan_refused(e)));
        }
        if self.config.log_events {
            eprintln!("armd: planning {} {names}", kind.name());
        }
        self.planning = Some(Planning {
            kind,
            names,
            stance: snapshot.stance,
            request: None,
            stopped: false,
            from_sequence,
        });
        Ok(())
    }

    /// `armctl sequence run`: takes the sequence if the arm is ready for a goal and
    /// every entry names a base of the world; the runner then feeds its entries to
    /// [`Self::start_goal`] one by one.
    fn accept_sequence(&mut self, cmd: &Command) -> CommandResponse {
        if self.planning.is_some() {
            return Abort::busy_with_goal().response();
        }
        if let Err(refusal) = self.ready_for_goal() {
            return refusal.response();
        }
        let entries = match Sequence::from_wire(&cmd.sequence, &self.planner()) {
            Ok(entries) => entries,
            Err(e) => return Abort::bad_request(format_args!("sequence refused: {e}")).response(),
        };
        self.goals_issued += 1;
        let id = goal_id::goal_id(self.config.incarnation, self.goals_issued);
        self.sequences.start(
            id,
            cmd.sequence.name.as_str(),
            cmd.sequence.entries,
            entries,
            &self.config.world,
        );
        self.note_goal(
            id,
            "accepted",
            format!("sequence {}", cmd.sequence.name.as_str()),
        );
        CommandResponse::accepted(id)
    }

    /// Moves the running sequence on: starts its next goal when the one before has
    /// ended, and keeps its record and log.
    fn run_sequence(&mut self) {
        if self.shutdown.load(Ordering::Acquire) {
            // No entry starts once the daemon is leaving (as no client's goal does).
            self.sequences.end_for(Abort::shutdown());
        } else if self.planning.is_none() && !self.worker.is_planning() && self.loop_is_idle() {
            if let Some(order) = self.sequences.next_order(Instant::now()) {
                let targets = order.targets;
                if let Err(refusal) = self.start_goal(order.kind, |_| Ok(targets), true) {
                    self.sequences.goal_refused(*refusal);
                }
            }
        }
        self.take_sequence_record();
    }

    /// The loop has no goal, handed over or running, in its newest snapshot (a goal's
    /// end can reach this thread before the snapshot that shows the loop idle).
    fn loop_is_idle(&mut self) -> bool {
        self.refresh();
        !self.handoff.goal_busy.load(Ordering::Acquire)
            && self.latest.is_some_and(|s| s.goal_id.is_none())
    }

    /// Writes the sequence record when it changed, and logs what the runner said. Once
    /// the daemon is leaving, a sequence that ends is not recorded as ended: the record
    /// keeps the entry it was under way in, so the next daemon says it was interrupted.
    fn take_sequence_record(&mut self) {
        if self.config.log_events {
            for line in self.sequences.said() {
                eprintln!("{line}");
            }
        } else {
            self.sequences.said();
        }
        if !self.config.record_stance {
            return;
        }
        if let Some(record) = self.sequences.record() {
            if !record.under_way && self.shutdown.load(Ordering::Acquire) {
                return;
            }
            if let Err(e) = sequence_record::write(&self.config.instance, &record) {
                if self.config.log_events {
                    eprintln!(
                        "armd: cannot write the sequence record {}: {e}; a daemon that replaces this one may not say the sequence was interrupted",
                        sequence_record::path(&self.config.instance).display()
                    );
                }
            }
        }
    }

    /// The loop's newest state if a goal may start from it; else why not.
    /// (The refusal is boxed: an [`Abort`] carries its text inline, and this is the
    /// command thread, not the loop.)
    fn ready_for_goal(&mut self) -> Result<LoopSnapshot, Box<Abort>> {
        if self.handoff.goal_busy.load(Ordering::Acquire) {
            return Err(Box::new(Abort::busy_with_goal()));
        }
        self.refresh();
        let Some(snapshot) = self.latest else {
            return Err(Box::new(Abort::waiting_for_backend()));
        };
        if snapshot.goal_id.is_some() {
            return Err(Box::new(Abort::busy_with_goal()));
        }
        if snapshot.estop != EmergencyStopState::Clear {
            return Err(Box::new(Abort::emergency_stop_braked(
                snapshot.estop_source.name(),
                snapshot.estop.name(),
            )));
        }
        if let Some(f) = snapshot.fault {
            return Err(Box::new(Abort::fault_holds(
                f.kind.name(),
                f.detail,
                remedy(f.kind),
            )));
        }
        if !snapshot.backend_alive {
            return Err(Box::new(Abort::no_live_feedback(
                snapshot.feedback_age_ns / 1_000_000,
            )));
        }
        Ok(snapshot)
    }

    /// Keeps the request of the goal being planned, to answer it when the plan is done.
    fn hold(&mut self, held: Vec<HeldRequest>) {
        for request in held {
            match &mut self.planning {
                Some(p) if p.request.is_none() => p.request = Some(request),
                // `take` holds one request at most, the one it gave the worker.
                _ => {
                    let _ = request.answer(Abort::busy_with_goal().response());
                }
            }
        }
    }

    /// Answers the planned goal's request once the worker is done: accepted and
    /// handed to the loop, rejected with the planner's reason, or (stopped while
    /// it was planned) accepted and ended `aborted: stopped by request` at once.
    fn answer_finished_plan(&mut self) {
        let Some(result) = self.worker.finished() else {
            return;
        };
        let Some(planning) = self.planning.take() else {
            return;
        };
        let response = match result {
            _ if planning.stopped => self.stopped_while_planned(&planning),
            Ok(Err(PlanError::Stopped)) => self.stopped_while_planned(&planning),
            Ok(Ok(plan)) => self.hand_to_loop(&planning, plan),
            Ok(Err(e)) => Abort::plan_refused(e).response(),
            Err(e) => Abort::plan_refused(e).response(),
        };
        if response.accepted == 0 {
            let asked = format!("{} {}", planning.kind.name(), planning.names);
            self.note_goal(
                0,
                OutcomeCode::Rejected.name(),
                format!("{asked}: {}", response.reason),
            );
        }
        if planning.from_sequence {
            if response.accepted == 0 {
                self.sequences.goal_refused(Abort {
                    cause: response.cause().unwrap_or(AbortCause::NoOutcome),
                    reason: response.reason,
                });
            } else {
                self.sequences.goal_accepted(response.goal_id);
                // A stop while it was planned ended it at once.
                if let Some(end) = self.last_end.filter(|e| e.goal_id == response.goal_id) {
                    self.sequences.goal_finished(&end);
                }
            }
        }
        if let Some(request) = planning.request {
            let _ = request.answer(response);
        }
    }

    /// A goal whose plan was stopped: it gets an id and ends there.
    fn stopped_while_planned(&mut self, planning: &Planning) -> CommandResponse {
        self.goals_issued += 1;
        let goal_id = goal_id::goal_id(self.config.incarnation, self.goals_issued);
        let abort = Abort::stopped();
        if self.config.log_events {
            eprintln!(
                "armd: goal {goal_id} ({} {}) {}: {} while it was planned",
                planning.kind.name(),
                planning.names,
                OutcomeCode::Aborted.name(),
                abort.reason
            );
        }
        self.last_end = Some(GoalEnd {
            goal_id,
            outcome: OutcomeCode::Aborted,
            abort,
        });
        self.own_events.push(DaemonEvent::GoalFinished);
        self.note_goal(
            goal_id,
            OutcomeCode::Aborted.name(),
            abort.reason.to_string(),
        );
        CommandResponse::accepted(goal_id)
    }

    /// A goal's start or end for the run's recording (`run.mcap`'s goal channel),
    /// queued for the telemetry writer; a full queue drops it.
    fn note_goal(&self, goal_id: u64, state: &str, detail: String) {
        let _ = self
            .handoff
            .recorded_goals
            .push(inchworm_recording::GoalNote {
                goal_id,
                wall_ns: inchworm_protocol::monotonic_ns(),
                state: state.to_string(),
                detail,
            });
    }

    /// A planned goal to the loop, if the arm is still ready for it.
    fn hand_to_loop(&mut self, planning: &Planning, plan: WalkPlan) -> CommandResponse {
        let snapshot = match self.ready_for_goal() {
            Ok(s) => s,
            Err(refusal) => return refusal.response(),
        };
        if snapshot.stance != planning.stance {
            return Abort::moved_while_planned().response();
        }
        self.goals_issued += 1;
        let goal_id = goal_id::goal_id(self.config.incarnation, self.goals_issued);
        self.handoff.goal_busy.store(true, Ordering::Release);
        if self
            .handoff
            .goals
            .push(GoalHandoff { goal_id, plan })
            .is_err()
        {
            self.handoff.goal_busy.store(false, Ordering::Release);
            return Abort::busy_handing_over().response();
        }
        if self.config.log_events {
            eprintln!(
                "armd: goal {goal_id} accepted: {} {}",
                planning.kind.name(),
                planning.names
            );
        }
        self.note_goal(
            goal_id,
            "accepted",
            format!("{} {}", planning.kind.name(), planning.names),
        );
        CommandResponse::accepted(goal_id)
    }

    /// Ends a plan under way with a refusal (the daemon is leaving).
    fn end_planning(&mut self, abort: Abort) {
        if let Some(planning) = self.planning.take() {
            self.worker.stop();
            if let Some(request) = planning.request {
                let _ = request.answer(abort.response());
            }
        }
    }

    /// `reset`: acknowledges a latched fault; refused while its cause is still there.
    /// A backend's own fault (a drive fault) goes to the backend, which clears it if it
    /// can (a driver's fault-reset sequence; a simulator ignores it).
    fn reset(&mut self) -> CommandResponse {
        self.refresh();
        if let Some(s) = self.latest.filter(|s| s.estop != EmergencyStopState::Clear) {
            return match emergency_stop::mirror(s.estop).reset_allowed() {
                Ok(()) => {
                    self.handoff.reset_requested.store(true, Ordering::Release);
                    CommandResponse {
                        reason: Reason::new("emergency stop cleared: the brakes come off"),
                        ..CommandResponse::accepted(0)
                    }
                }
                Err(e) => Abort::emergency_stop_refused(e).response(),
            };
        }
        match self.latest.and_then(|s| s.fault) {
            None => CommandResponse::accepted(0),
            Some(f) if f.kind == DaemonFault::BackendFault => {
                self.handoff.reset_requested.store(true, Ordering::Release);
                CommandResponse {
                    reason: Reason::new("sent to the backend"),
                    ..CommandResponse::accepted(0)
                }
            }
            Some(f)
                if matches!(
                    f.kind,
                    DaemonFault::LatchMismatch | DaemonFault::TrackingError
                ) =>
            {
                self.handoff.reset_requested.store(true, Ordering::Release);
                CommandResponse::accepted(0)
            }
            Some(f) => {
                Abort::reset_cannot_clear(f.kind.name(), f.detail, remedy(f.kind)).response()
            }
        }
    }

    /// `estop`: the loop stops at once (a goal being planned is given up, as for a stop).
    /// `estop --release`: refused while the arm is stopping or the backend's input is
    /// pressed, as the loop would refuse it.
    fn emergency_stop(&mut self, kind: CommandKind) -> CommandResponse {
        if kind == CommandKind::EmergencyStop {
            self.handoff.estop_requested.store(true, Ordering::Release);
            if let Some(p) = &mut self.planning {
                p.stopped = true;
                self.worker.stop();
            }
            if self.config.log_events {
                eprintln!("armd: emergency stop requested");
            }
            self.sequences
                .end_for(Abort::emergency_stop(EmergencyStopSource::Command.name()));
            return CommandResponse::accepted(0);
        }
        self.refresh();
        let Some(s) = self.latest else {
            return Abort::loop_not_started().response();
        };
        match emergency_stop::mirror(s.estop).release(s.estop_input) {
            Ok(()) => {
                self.handoff
                    .estop_release_requested
                    .store(true, Ordering::Release);
                CommandResponse::accepted(0)
            }
            Err(e) => Abort::emergency_stop_refused(e).response(),
        }
    }

    /// A jog command: refused unless the arm stands on one end, idle, with no fault and
    /// no emergency stop; else handed to the loop with the collision check of the stance
    /// when the loop has not had it (built here: the loop allocates nothing).
    fn jog(&mut self, cmd: &Command, kind: CommandKind) -> CommandResponse {
        while let Some(spent) = self.handoff.jog_checks_spent.pop() {
            drop(spent);
        }
        if let Err(e) = cmd.validate() {
            return Abort::malformed_jog(e).response();
        }
        if self.planning.is_some() {
            return Abort::busy_with_goal().response();
        }
        self.refresh();
        let Some(s) = self.latest else {
            return Abort::loop_not_started().response();
        };
        if s.goal_id.is_some() || self.handoff.goal_busy.load(Ordering::Acquire) {
            return Abort::jog_refused("a goal is running; stop it first").response();
        }
        if self.sequences.is_active() {
            return Abort::jog_refused("a sequence is running; `armctl stop` ends it").response();
        }
        if s.estop != EmergencyStopState::Clear {
            return Abort::jog_refused(
                "emergency stop; `armctl estop --release`, then `armctl reset`",
            )
            .response();
        }
        if s.latched[0] && s.latched[1] {
            return Abort::jog_refused(
                "the arm stands in double support (both ends latched, the chain is closed); step first",
            )
            .response();
        }
        if !s.latched[s.stance.support.index()] {
            return Abort::jog_refused("the support end is not reported latched").response();
        }
        if let Some(f) = s.fault {
            return Abort::jog_refused(format_args!(
                "fault: {}: {} ({})",
                f.kind.name(),
                f.detail,
                remedy(f.kind)
            ))
            .response();
        }
        if !s.backend_alive {
            return Abort::jog_refused("no live feedback from the backend").response();
        }
        let stance = s.stance;
        let check = (self.jog_check_stance != Some(stance))
            .then(|| Box::new(self.planner().jog_check(&stance)));
        let j = &cmd.jog;
        let jog_kind = match kind {
            CommandKind::JogJoint => JogKind::Joint {
                joint: usize::from(j.joint) - 1,
                speed: j.velocity[0],
            },
            _ => JogKind::Cartesian {
                linear: [j.velocity[0], j.velocity[1], j.velocity[2]],
                angular: [j.velocity[3], j.velocity[4], j.velocity[5]],
                frame: if j.frame == JogFrameCode::End as u8 {
                    JogFrame::End
                } else {
                    JogFrame::World
                },
            },
        };
        let had_check = check.is_some();
        let order = JogOrder {
            kind: jog_kind,
            sent_ns: j.sent_ns,
            stance,
            check,
        };
        if self.handoff.jogs.push(order).is_err() {
            return Abort::busy_jog_queue().response();
        }
        if had_check {
            self.jog_check_stance = Some(stance);
        }
        CommandResponse::accepted(0)
    }

    fn drain_events(&mut self) -> Vec<DaemonEvent> {
        let mut out = std::mem::take(&mut self.own_events);
        while let Some(e) = self.handoff.events.pop() {
            let log = self.config.log_events;
            match e {
                LoopEvent::GoalStarted { goal_id } => {
                    if log {
                        eprintln!("armd: goal {goal_id} started");
                    }
                }
                LoopEvent::GoalFinished(end) => {
                    if log {
                        eprintln!(
                            "armd: goal {} {}{}{}",
                            end.goal_id,
                            end.outcome.name(),
                            if end.abort.reason.is_empty() {
                                ""
                            } else {
                                ": "
                            },
                            end.abort.reason
                        );
                    }
                    self.last_end = Some(end);
                    self.sequences.goal_finished(&end);
                    self.note_goal(
                        end.goal_id,
                        end.outcome.name(),
                        end.abort.reason.to_string(),
                    );
                    out.push(DaemonEvent::GoalFinished);
                }
                LoopEvent::Latched { end, base } => {
                    if log {
                        eprintln!("armd: end {end} latched on {}", self.base_name(base));
                    }
                    out.push(DaemonEvent::Latched);
                }
                LoopEvent::Unlatched { end } => {
                    if log {
                        eprintln!("armd: end {end} unlatched");
                    }
                    out.push(DaemonEvent::Unlatched);
                }
                LoopEvent::Fault { reason } => {
                    if log {
                        eprintln!("armd: fault: {reason}");
                    }
                    out.push(DaemonEvent::Fault);
                }
                LoopEvent::FaultCleared => {
                    if log {
                        eprintln!("armd: fault cleared by reset");
                    }
                }
                LoopEvent::EmergencyStop { state, source } => {
                    if log {
                        eprintln!("armd: emergency stop ({}): {}", source.name(), state.name());
                    }
                    out.push(DaemonEvent::Fault);
                }
            }
        }
        out
    }

    fn base_name(&self, base: i32) -> String {
        usize::try_from(base)
            .ok()
            .and_then(|i| self.config.world.bases.get(i))
            .map_or_else(|| format!("base #{base}"), |b| b.name.clone())
    }

    fn status(&self) -> Option<Status> {
        let output = &self.handoff.output;
        let output_fault = output.first_error().map_or(Reason::empty(), Reason::new);
        let fingerprints = self.config.fingerprints();
        let Some(s) = self.latest else {
            // The loop has not started: it waits for the backend's first feedback.
            return Some(Status {
                phase: PhaseCode::WaitingForBackend as u8,
                records_unwritten: output.unwritten(),
                output_fault,
                arm_fingerprint: fingerprints.arm,
                world_fingerprint: fingerprints.world,
                rate_hz: self.config.rate_hz,
                published_ns: inchworm_protocol::monotonic_ns(),
                ..Status::empty()
            });
        };
        let latched_base = s.latched_base;
        let target = s
            .target_base
            .and_then(|i| self.config.world.bases.get(i))
            .map_or(Name::empty(), |b| Name::new(&b.name));
        let (last_outcome, last_goal_id, last_abort) = match self.last_end {
            Some(e) => (e.outcome, e.goal_id, e.abort),
            None => (OutcomeCode::None, 0, Abort::none()),
        };
        let (fault_code, fault_detail) = match s.fault {
            Some(f) => (f.kind, f.detail),
            None => (DaemonFault::None, Reason::empty()),
        };
        Some(Status {
            version: PROTOCOL_VERSION,
            phase: s.phase as u8,
            support_end: s.stance.support.index() as u8,
            latched: [s.latched[0] as u8, s.latched[1] as u8],
            latched_base,
            last_outcome: last_outcome as u8,
            goal_active: s.goal_id.is_some() as u8,
            steps_done: s.steps_done,
            steps_total: s.steps_total,
            step_progress: s.step_progress,
            tick: s.tick,
            missed_deadlines: s.missed_deadlines,
            support_roll: s.stance.support_roll,
            active_goal_id: s.goal_id.unwrap_or(0),
            last_goal_id,
            q: s.q.into(),
            target_base: target,
            latched_base_names: latched_base.map(|b| {
                usize::try_from(b)
                    .ok()
                    .and_then(|i| self.config.world.bases.get(i))
                    .map_or(Name::empty(), |base| Name::new(&base.name))
            }),
            last_reason: last_abort.reason,
            last_cause: last_abort.cause as u8,
            daemon_incarnation: self.config.incarnation,
            backend_incarnation: s.backend_incarnation,
            q_measured: s.q_measured.into(),
            feedback_age_ms: u32::try_from(s.feedback_age_ns / 1_000_000).unwrap_or(u32::MAX),
            backend_alive: s.backend_alive as u8,
            fault_code: fault_code as u8,
            magnet_on: s.magnet_on.map(u8::from),
            fault_detail,
            records_unwritten: output.unwritten(),
            output_fault,
            arm_fingerprint: fingerprints.arm,
            world_fingerprint: fingerprints.world,
            rate_hz: self.config.rate_hz,
            drives: s.drives,
            stance_record_unix_s: self.handoff.stance_record_unix_s.load(Ordering::Relaxed),
            estop: s.estop as u8,
            estop_source: s.estop_source as u8,
            brakes_engaged: s.brakes_engaged as u8,
            estop_input: s.estop_input as u8,
            jog_active: s.jog_active as u8,
            _estop_pad: [0; 3],
            jog_commands: s.jog_commands,
            jog_sent_ns: s.jog_latency.0,
            jog_moved_ns: s.jog_latency.1,
            jog_stop: s.jog_stop,
            latch_health: s.latch_health,
            sequence: self.sequences.status(),
            // Stamped as it is built: `status()` is called right before the send.
            published_ns: inchworm_protocol::monotonic_ns(),
        })
    }
}

/// The runner a daemon starts with: one that says the sequence a daemon before it was
/// running was interrupted, if its record says one was under way; runs nothing.
fn remembered_sequence(config: &DaemonConfig) -> SequenceRunner {
    if !config.record_stance {
        return SequenceRunner::new();
    }
    match sequence_record::read(&config.instance) {
        Ok(Some(record)) if record.under_way => SequenceRunner::interrupted(&record),
        Ok(_) => SequenceRunner::new(),
        Err(e) => {
            if config.log_events {
                eprintln!("armd: {e}; it is ignored (no sequence is resumed either way)");
            }
            SequenceRunner::new()
        }
    }
}

/// What ends a fault, for the rejection text.
fn remedy(kind: DaemonFault) -> &'static str {
    match kind {
        DaemonFault::None => "none",
        DaemonFault::BackendLost => "it clears when the backend answers again",
        DaemonFault::BackendFault => "try `armctl reset`",
        DaemonFault::LatchMismatch | DaemonFault::TrackingError => {
            "check the arm, then `armctl reset`"
        }
        DaemonFault::SetupMismatch => "start both with the same --arm and --world",
    }
}
