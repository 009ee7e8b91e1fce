//! A model of the step machine, the two magnets and the faults, for an
//! exhaustive check with stateright.
//!
//! What is modelled: one daemon (its phase, support end, magnet commands,
//! goal, stop flag, latch attempts, the backend incarnation it has seen), one
//! backend (up or not, its incarnation, the magnets it applies), the physical
//! latches, and up to [`GOALS`] goal requests. A daemon tick reads the
//! feedback, advances the phase, applies the release guard and publishes.
//! Faults, at most [`FAULTS`] per run: latch failure (the target cannot be
//! captured), magnet drop (a latched end lets go while the other holds),
//! backend loss, backend restart (a new incarnation, its latches either the
//! real ones or the world's start), daemon restart (it adopts the backend's
//! latches), stop, shutdown.
//!
//! How it is tied to the code: phases are the wire's [`PhaseCode`]; every
//! phase change is drawn from [`crate::phase_table`], the table the soak holds
//! the real `StepMachine` to on every tick; the magnets pass through the real
//! guard, [`inchworm_daemon::r#loop::step_machine::guard_last_hold`]; the attempt limit
//! is the real [`StepTuning`] default.
//!
//! The supervision rules are modelled as the design wants them (issue 8,
//! sections 2 and 3, as `daemon/src/supervision.rs` implements them): no goal
//! is accepted without live feedback; a tick without live feedback ends the
//! goal (`aborted: backend lost`) and decelerates to a hold (a stop is the only
//! motion commanded blind); a new incarnation is held on until the daemon's
//! belief matches its latches. Feedback loss is seen at the next tick here; the
//! real loop needs its feedback timeout (0.5 s) to notice, and follows the old
//! trajectory until then. The read and the publish of one tick are one step:
//! a backend restart between them is not modelled.
use crate::phase_table::successors;
use inchworm_daemon::r#loop::step_machine::guard_last_hold;
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::PhaseCode;
use stateright::{Model, Property};

/// Goal requests per run.
pub const GOALS: usize = 2;
/// Faults per run (each of latch failure, magnet drop, backend loss, backend
/// restart, daemon restart counts one).
pub const FAULTS: u8 = 2;

/// How an accepted goal ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    Succeeded,
    Rejected,
    AbortedStopped,
    AbortedShutdown,
    AbortedBackendLost,
    AbortedLatch,
    AbortedRelease,
    AbortedIk,
    /// The daemon restarted: the client is told the goal is lost.
    LostWithDaemon,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Goal {
    pub id: u8,
    pub steps_left: u8,
    /// Set once the goal's fate is known; reported when the phase is idle.
    pub ending: Option<Outcome>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ArmState {
    // The daemon.
    pub daemon_up: bool,
    pub shutting_down: bool,
    pub phase: PhaseCode,
    pub support: usize,
    pub magnet_on: [bool; 2],
    pub believed_latched: [bool; 2],
    pub seen_incarnation: u8,
    /// After a new incarnation: goals refused until belief and latches agree.
    pub resyncing: bool,
    pub goal: Option<Goal>,
    pub stop_requested: bool,
    pub attempts: u32,
    /// The last tick commanded motion.
    pub moving: bool,
    /// The last tick commanded motion other than a stop without live feedback (never set).
    pub moved_blind: bool,
    // The backend and the arm.
    pub backend_up: bool,
    pub incarnation: u8,
    pub applied_magnets: [bool; 2],
    pub latched: [bool; 2],
    /// The swing end is inside a base's capture envelope.
    pub swing_at_base: bool,
    /// The target cannot be captured (a latch failure fault).
    pub target_uncapturable: bool,
    // Bookkeeping.
    pub requested: u8,
    pub accepted: [bool; GOALS],
    pub outcomes: [u8; GOALS],
    pub last_outcome: [Option<Outcome>; GOALS],
    pub faults: u8,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// A client sends a goal of 1 or 2 steps.
    Request {
        steps: u8,
    },
    Stop,
    Shutdown,
    /// One daemon tick that ends in `next` (one of the phase table's successors, or the same phase).
    Tick {
        next: PhaseCode,
    },
    /// A magnet settles: latches when on and at a base, releases when off.
    Settle {
        end: usize,
    },
    LatchFailure,
    MagnetDrop {
        end: usize,
    },
    BackendLoss,
    /// A new incarnation answers; `at_world_start`: it reports end 0 latched only.
    BackendRestart {
        at_world_start: bool,
    },
    DaemonRestart,
}

/// The model: the step machine's attempt limit from the real tuning, and the
/// feedback rule, which can be switched off to show what its absence breaks.
#[derive(Debug, Clone)]
pub struct StepModel {
    pub latch_attempts: u32,
    /// A tick without live feedback ends the goal and holds (the design); when
    /// off, the machine runs on with its last feedback, as armd's loop does
    /// today until its feedback timeout.
    pub hold_without_feedback: bool,
}

impl Default for StepModel {
    fn default() -> Self {
        StepModel {
            latch_attempts: StepTuning::default().latch_attempts,
            hold_without_feedback: true,
        }
    }
}

impl ArmState {
    /// The world's start: end 0 latched on the first base, end 1 free, idle.
    pub fn start() -> ArmState {
        ArmState {
            daemon_up: true,
            shutting_down: false,
            phase: PhaseCode::Idle,
            support: 0,
            magnet_on: [true, false],
            believed_latched: [true, false],
            seen_incarnation: 1,
            resyncing: false,
            goal: None,
            stop_requested: false,
            attempts: 0,
            moving: false,
            moved_blind: false,
            backend_up: true,
            incarnation: 1,
            applied_magnets: [true, false],
            latched: [true, false],
            swing_at_base: false,
            target_uncapturable: false,
            requested: 0,
            accepted: [false; GOALS],
            outcomes: [0; GOALS],
            last_outcome: [None; GOALS],
            faults: 0,
        }
    }

    fn swing(&self) -> usize {
        1 - self.support
    }

    /// The daemon has feedback from the backend incarnation it believes in.
    pub fn feedback_live(&self) -> bool {
        self.backend_up && self.seen_incarnation == self.incarnation
    }

    fn record(&mut self, id: u8, outcome: Outcome) {
        let i = id as usize;
        self.outcomes[i] = self.outcomes[i].saturating_add(1);
        self.last_outcome[i] = Some(outcome);
    }

    fn end_goal(&mut self, outcome: Outcome) {
        if let Some(g) = self.goal.as_mut() {
            g.ending.get_or_insert(outcome);
        }
    }

    /// The goal's outcome is reported once the phase is idle.
    fn report_if_idle(&mut self) {
        if self.phase != PhaseCode::Idle {
            return;
        }
        if let Some(g) = self.goal.take() {
            // A goal left idle without an outcome is a defect the properties catch.
            if let Some(outcome) = g.ending {
                self.record(g.id, outcome);
            }
            self.stop_requested = false;
        }
    }

    fn is_motion(phase: PhaseCode) -> bool {
        matches!(
            phase,
            PhaseCode::Retreat
                | PhaseCode::Transfer
                | PhaseCode::Approach
                | PhaseCode::BackOff
                | PhaseCode::Stopping
        )
    }

    /// A goal of `steps` steps asked for: refused unless the daemon is idle on live
    /// feedback with its support latched; taken, it starts with a release (or with the
    /// transfer when the swing end is free already).
    fn request(&mut self, steps: u8) {
        let id = self.requested;
        self.requested += 1;
        let ready = self.feedback_live()
            && !self.resyncing
            && self.goal.is_none()
            && self.phase == PhaseCode::Idle
            && self.believed_latched[self.support];
        if !ready {
            self.record(id, Outcome::Rejected);
            return;
        }
        self.accepted[id as usize] = true;
        self.goal = Some(Goal {
            id,
            steps_left: steps,
            ending: None,
        });
        self.stop_requested = false;
        self.attempts = 0;
        self.phase = if self.believed_latched[self.swing()] {
            PhaseCode::Release
        } else {
            PhaseCode::Transfer
        };
    }

    /// End `end`'s magnet settles: it latches (on, and capturable there) or lets go (off);
    /// `None` when neither can happen.
    fn settle(&mut self, end: usize) -> Option<()> {
        let capturable = end == self.support || (self.swing_at_base && !self.target_uncapturable);
        if self.applied_magnets[end] && !self.latched[end] && capturable {
            self.latched[end] = true;
        } else if !self.applied_magnets[end] && self.latched[end] {
            self.latched[end] = false;
        } else {
            return None;
        }
        Some(())
    }

    /// A new backend incarnation comes up (a simulator at the world's start reports end 0
    /// latched, end 1 free) and energises the magnets of the ends it reports latched.
    fn backend_restart(&mut self, at_world_start: bool) {
        self.faults += 1;
        self.backend_up = true;
        self.incarnation += 1;
        if at_world_start {
            self.latched = [true, false];
        }
        self.applied_magnets = self.latched;
    }

    /// A new daemon: the old one's goal is lost (its client learns so); the new one starts
    /// from the backend's first feedback, adopts the latches it reports (support: a
    /// latched end) and commands those magnets on (published by the caller).
    fn daemon_restart(&mut self) {
        self.faults += 1;
        if let Some(g) = self.goal.take() {
            self.record(g.id, g.ending.unwrap_or(Outcome::LostWithDaemon));
        }
        self.phase = PhaseCode::Idle;
        self.stop_requested = false;
        self.attempts = 0;
        self.moving = false;
        self.moved_blind = false;
        self.seen_incarnation = self.incarnation;
        self.resyncing = false;
        self.believed_latched = self.latched;
        self.magnet_on = self.latched;
        if !self.latched[self.support] {
            self.support = 1 - self.support;
        }
        self.swing_at_base = self.latched[1 - self.support];
    }

    /// Whether the support end is physically held and the swing end's state is known.
    fn belief_matches(&self) -> bool {
        self.believed_latched[self.support]
            && self.believed_latched == self.latched
            && self.magnet_on == self.latched
    }
}

/// One tick's move from one phase to the next, as the phase rules read it.
#[derive(Clone, Copy)]
struct PhaseMove {
    from: PhaseCode,
    to: PhaseCode,
    /// A stop was asked for before this tick.
    stop: bool,
    /// The goal has its outcome already and is winding down.
    ending: bool,
    support: usize,
    swing: usize,
}

impl StepModel {
    /// The successor phases a tick may reach from `s`, and the effects on the state.
    fn tick(&self, s: &ArmState, next: PhaseCode) -> Option<ArmState> {
        let mut n = s.clone();
        n.moving = false;
        n.moved_blind = false;
        if !s.backend_up && self.hold_without_feedback {
            return Self::hold_without_feedback(s, n, next);
        }
        Self::read_feedback(s, &mut n);
        if n.resyncing {
            return Self::resync(n, next).map(|n| self.publish(n));
        }

        // Advance the phase: `next` must be the phase itself or one of the table's successors.
        if next != s.phase && !successors(s.phase).any(|p| p == next) {
            return None;
        }
        let step = PhaseMove {
            from: s.phase,
            to: next,
            stop: s.stop_requested,
            ending: s.goal.and_then(|g| g.ending).is_some(),
            support: s.support,
            swing: s.swing(),
        };
        match (s.phase, next) {
            (PhaseCode::Idle, PhaseCode::Idle) => {}
            (PhaseCode::Idle, _) => return None, // goals start in `Request`
            (PhaseCode::Release, _) => Self::release(&mut n, step)?,
            (from, _) if ArmState::is_motion(from) => Self::motion(&mut n, step)?,
            (PhaseCode::Latch, _) => self.latch(&mut n, step)?,
            (PhaseCode::DoubleSupport, PhaseCode::DoubleSupport | PhaseCode::SupportSwap) => {}
            (PhaseCode::SupportSwap, _) => Self::support_swap(&mut n, step)?,
            _ => return None,
        }
        n.phase = next;
        n.report_if_idle();
        Some(self.publish(n))
    }

    /// No feedback: the goal ends with that cause; motion decelerates to a hold
    /// (`Stopping`), anything else holds at once. Nothing reaches a backend that is gone.
    fn hold_without_feedback(s: &ArmState, mut n: ArmState, next: PhaseCode) -> Option<ArmState> {
        if s.goal.is_some() {
            n.end_goal(Outcome::AbortedBackendLost);
            n.stop_requested = true;
        }
        let allowed: &[PhaseCode] = match s.phase {
            PhaseCode::Stopping => &[PhaseCode::Stopping, PhaseCode::Idle],
            p if ArmState::is_motion(p) => &[PhaseCode::Stopping],
            _ => &[PhaseCode::Idle],
        };
        if !allowed.contains(&next) {
            return None;
        }
        n.phase = next;
        n.moving = next == PhaseCode::Stopping;
        n.report_if_idle();
        Some(n)
    }

    /// Reads the feedback: the latches it reports, and a new incarnation, which holds where
    /// it is, adopts nothing blindly and ends the goal.
    fn read_feedback(s: &ArmState, n: &mut ArmState) {
        if s.backend_up {
            n.believed_latched = s.latched;
        }
        if s.backend_up && s.seen_incarnation != s.incarnation {
            n.seen_incarnation = s.incarnation;
            n.resyncing = true;
            if s.goal.is_some() {
                n.end_goal(Outcome::AbortedBackendLost);
            }
            n.phase = PhaseCode::Idle;
            n.report_if_idle();
        }
    }

    /// Resyncing: hold; re-assert the magnets of the latched ends; take the stance the
    /// backend reports.
    fn resync(mut n: ArmState, next: PhaseCode) -> Option<ArmState> {
        if next != PhaseCode::Idle {
            return None;
        }
        let (support, swing) = (n.support, n.swing());
        n.magnet_on = n.believed_latched;
        if !n.believed_latched[support] && n.believed_latched[swing] {
            n.support = swing;
        }
        n.swing_at_base = n.believed_latched[n.swing()];
        n.resyncing = !n.belief_matches();
        Some(n)
    }

    /// Out of `Release`: refused unless the support is latched, on once the swing end let go.
    fn release(n: &mut ArmState, step: PhaseMove) -> Option<()> {
        let PhaseMove {
            to: p,
            stop,
            support,
            swing,
            ..
        } = step;
        n.magnet_on[swing] = false;
        if !n.believed_latched[support] {
            // Release refused: the support end is not confirmed latched.
            if p != PhaseCode::Idle {
                return None;
            }
            n.magnet_on[swing] = true;
            n.end_goal(Outcome::AbortedRelease);
        } else if !n.believed_latched[swing] {
            match p {
                PhaseCode::Retreat if !stop => n.swing_at_base = false,
                PhaseCode::Idle if stop => n.end_goal(Outcome::AbortedStopped),
                _ => return None,
            }
        } else if p == PhaseCode::Idle {
            // Unlatch not confirmed in time.
            n.magnet_on[swing] = true;
            n.end_goal(Outcome::AbortedRelease);
        } else if p != PhaseCode::Release {
            return None;
        }
        Some(())
    }

    /// Out of a motion phase (retreat, transfer, approach, back-off, stopping).
    fn motion(n: &mut ArmState, step: PhaseMove) -> Option<()> {
        let PhaseMove {
            from,
            to: p,
            stop,
            ending,
            swing,
            ..
        } = step;
        n.moving = true;
        n.swing_at_base = false;
        match p {
            // A stop nobody asked for is an IK failure decelerating.
            PhaseCode::Stopping if !stop => n.end_goal(Outcome::AbortedIk),
            PhaseCode::Stopping => {}
            PhaseCode::Idle => {
                if from == PhaseCode::BackOff && ending {
                } else if from == PhaseCode::Stopping {
                    n.end_goal(if stop {
                        Outcome::AbortedStopped
                    } else {
                        Outcome::AbortedIk
                    });
                } else if stop {
                    n.end_goal(Outcome::AbortedStopped);
                } else {
                    return None;
                }
            }
            PhaseCode::Latch => {
                n.moving = false;
                n.swing_at_base = true;
                n.magnet_on[swing] = true;
            }
            PhaseCode::Approach if from == PhaseCode::BackOff && (ending || stop) => return None,
            _ if stop && p != from => return None,
            _ => {}
        }
        Some(())
    }

    /// Out of `Latch`: double support once latched, a back-off (and another attempt, up
    /// to the limit) when not, idle on a stop.
    fn latch(&self, n: &mut ArmState, step: PhaseMove) -> Option<()> {
        let PhaseMove {
            to: p, stop, swing, ..
        } = step;
        n.magnet_on[swing] = true;
        match p {
            PhaseCode::DoubleSupport if n.believed_latched[swing] => {}
            PhaseCode::Idle if !n.believed_latched[swing] && stop => {
                n.magnet_on[swing] = false;
                n.end_goal(Outcome::AbortedStopped);
            }
            PhaseCode::BackOff if !n.believed_latched[swing] && !stop => {
                n.magnet_on[swing] = false;
                n.attempts += 1;
                if n.attempts >= self.latch_attempts {
                    n.end_goal(Outcome::AbortedLatch);
                }
            }
            PhaseCode::Latch if !n.believed_latched[swing] => {}
            _ => return None,
        }
        Some(())
    }

    /// Out of `SupportSwap`: the swing end is the support now; the goal succeeds after
    /// its last step, or the next step starts with a release.
    fn support_swap(n: &mut ArmState, step: PhaseMove) -> Option<()> {
        let PhaseMove {
            to: p, stop, swing, ..
        } = step;
        if p == PhaseCode::SupportSwap {
            return None;
        }
        n.support = swing;
        n.attempts = 0;
        n.swing_at_base = true;
        let g = n.goal.as_mut()?;
        g.steps_left -= 1;
        let last = g.steps_left == 0;
        match p {
            PhaseCode::Idle if last => n.end_goal(Outcome::Succeeded),
            PhaseCode::Idle if stop => n.end_goal(Outcome::AbortedStopped),
            // The next step: the new swing end is latched, so it starts with a release.
            PhaseCode::Release if !last && !stop => {}
            _ => return None,
        }
        Some(())
    }

    /// The guard, then the setpoint reaches the backend.
    fn publish(&self, mut n: ArmState) -> ArmState {
        let (magnets, _) = guard_last_hold(n.believed_latched, n.magnet_on);
        n.magnet_on = magnets;
        n.moved_blind = n.moving && n.phase != PhaseCode::Stopping && !n.feedback_live();
        if n.backend_up {
            n.applied_magnets = n.magnet_on;
        }
        n
    }
}

impl Model for StepModel {
    type State = ArmState;
    type Action = Action;

    fn init_states(&self) -> Vec<ArmState> {
        vec![ArmState::start()]
    }

    fn actions(&self, s: &ArmState, actions: &mut Vec<Action>) {
        if s.daemon_up {
            if (s.requested as usize) < GOALS && !s.shutting_down {
                actions.push(Action::Request { steps: 1 });
                actions.push(Action::Request { steps: 2 });
            }
            if s.goal.is_some() && !s.stop_requested {
                actions.push(Action::Stop);
            }
            if !s.shutting_down {
                actions.push(Action::Shutdown);
            }
            actions.push(Action::Tick { next: s.phase });
            for next in successors(s.phase) {
                actions.push(Action::Tick { next });
            }
        }
        if s.backend_up {
            for end in 0..2 {
                if s.applied_magnets[end] != s.latched[end] {
                    actions.push(Action::Settle { end });
                }
            }
        }
        if s.faults < FAULTS {
            if !s.target_uncapturable {
                actions.push(Action::LatchFailure);
            }
            // A drop while the other end is latched and commanded on. (A drop while the
            // other end is being released is a double fault no daemon can prevent: it
            // would take a release interlock in the backend.)
            for end in 0..2 {
                let other = 1 - end;
                if s.latched[end] && s.latched[other] && s.applied_magnets[other] {
                    actions.push(Action::MagnetDrop { end });
                }
            }
            if s.backend_up {
                actions.push(Action::BackendLoss);
            }
            actions.push(Action::BackendRestart {
                at_world_start: false,
            });
            actions.push(Action::BackendRestart {
                at_world_start: true,
            });
            // A daemon starts only once a backend answers (armd waits for the first feedback).
            if s.daemon_up && !s.shutting_down && s.backend_up {
                actions.push(Action::DaemonRestart);
            }
        }
    }

    fn next_state(&self, s: &ArmState, action: Action) -> Option<ArmState> {
        let mut n = s.clone();
        match action {
            Action::Request { steps } => n.request(steps),
            Action::Stop => n.stop_requested = true,
            Action::Shutdown => {
                n.shutting_down = true;
                if n.goal.is_some() {
                    n.stop_requested = true;
                    n.end_goal(Outcome::AbortedShutdown);
                }
            }
            Action::Tick { next } => {
                if s.shutting_down && s.goal.is_none() && s.phase == PhaseCode::Idle {
                    // The daemon leaves; the backend keeps the magnets as last applied.
                    n.daemon_up = false;
                    n.moving = false;
                    n.moved_blind = false;
                    return Some(n);
                }
                n = self.tick(s, next)?;
            }
            Action::Settle { end } => n.settle(end)?,
            Action::LatchFailure => {
                n.faults += 1;
                n.target_uncapturable = true;
            }
            Action::MagnetDrop { end } => {
                n.faults += 1;
                n.latched[end] = false;
                n.applied_magnets[end] = false;
            }
            Action::BackendLoss => {
                n.faults += 1;
                n.backend_up = false;
            }
            Action::BackendRestart { at_world_start } => n.backend_restart(at_world_start),
            Action::DaemonRestart => {
                n.daemon_restart();
                n = self.publish(n);
            }
        }
        Some(n)
    }

    fn properties(&self) -> Vec<Property<Self>> {
        vec![
            Property::always("the arm never has both ends free", |_, s: &ArmState| {
                s.latched[0] || s.latched[1]
            }),
            Property::always("a goal has at most one outcome", |_, s: &ArmState| {
                s.outcomes.iter().all(|&n| n <= 1)
            }),
            Property::always(
                "at rest, every accepted goal has exactly one outcome",
                |_, s: &ArmState| {
                    s.goal.is_some() || (0..GOALS).all(|i| !s.accepted[i] || s.outcomes[i] == 1)
                },
            ),
            Property::always(
                "no motion but a stop is commanded without live feedback",
                |_, s: &ArmState| !s.moved_blind,
            ),
            Property::always(
                "a latched end is released only while the other is latched",
                |_, s: &ArmState| {
                    (0..2).all(|e| {
                        !(s.believed_latched[e] && !s.magnet_on[e] && !s.believed_latched[1 - e])
                    })
                },
            ),
            Property::eventually(
                "every accepted goal ends with an outcome",
                |_, s: &ArmState| (0..GOALS).all(|i| !s.accepted[i] || s.outcomes[i] == 1),
            ),
            Property::sometimes("a two-step walk succeeds", |_, s: &ArmState| {
                s.support == 0
                    && s.last_outcome.contains(&Some(Outcome::Succeeded))
                    && s.latched == [true, true]
            }),
            Property::sometimes("a goal is aborted for a lost backend", |_, s: &ArmState| {
                s.last_outcome.contains(&Some(Outcome::AbortedBackendLost))
            }),
            Property::sometimes("a goal is lost with its daemon", |_, s: &ArmState| {
                s.last_outcome.contains(&Some(Outcome::LostWithDaemon))
            }),
            Property::sometimes(
                "a goal aborts after its latch attempts",
                |_, s: &ArmState| s.last_outcome.contains(&Some(Outcome::AbortedLatch)),
            ),
            Property::sometimes("a stop aborts a goal", |_, s: &ArmState| {
                s.last_outcome.contains(&Some(Outcome::AbortedStopped))
            }),
            Property::sometimes("a shutdown aborts a goal", |_, s: &ArmState| {
                s.last_outcome.contains(&Some(Outcome::AbortedShutdown))
            }),
        ]
    }
}
