//! The planning worker: the thread of armd that plans goals, so that the
//! command thread keeps serving requests and publishing status and events
//! while a plan runs. It runs below the loop (SCHED_OTHER, off the loop's CPU
//! when the loop is pinned: `rt_settings::below_loop`), plans one goal at a
//! time, and gives a plan up between two steps once asked to stop.
use crate::config::DaemonConfig;
use crate::rt::rt_settings;
use crossbeam::channel::{self, Receiver, Sender, TryRecvError};
use inchworm_kinematics::JointVector;
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{PlanError, Planner, WalkPlan};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A goal to plan: the bases of a walk (one for a step) from a stance and joints.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    pub stance: Stance,
    pub q: JointVector,
    pub targets: Vec<usize>,
}

/// The command thread's handle on the worker.
pub struct PlanningWorker {
    requests: Option<Sender<PlanRequest>>,
    results: Receiver<Result<WalkPlan, PlanError>>,
    stop: Arc<AtomicBool>,
    /// A plan was asked for and its result not taken yet.
    planning: bool,
    thread: Option<JoinHandle<()>>,
}

/// Why a plan cannot be asked for or taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WorkerError {
    #[error("the planning worker is planning another goal")]
    Busy,
    #[error("the planning worker has stopped")]
    Gone,
}

impl PlanningWorker {
    /// Starts the worker thread with its own copy of the arm, world and tuning.
    pub fn start(config: &DaemonConfig) -> std::io::Result<PlanningWorker> {
        let (requests, jobs) = channel::bounded::<PlanRequest>(1);
        let (done, results) = channel::bounded(1);
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let config = config.clone();
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("armd-planner".into())
                .spawn(move || {
                    let report = rt_settings::below_loop(config.rt.cpu);
                    if config.log_events {
                        eprintln!("armd: planning worker: {}", report.line());
                    }
                    let planner = Planner {
                        model: &config.model,
                        world: &config.world,
                        tuning: &config.tuning,
                        dt: 1.0 / config.rate_hz,
                    };
                    let stopped = || stop.load(Ordering::Acquire);
                    for job in jobs {
                        let plan =
                            planner.plan_walk_unless(job.stance, job.q, &job.targets, &stopped);
                        if done.send(plan).is_err() {
                            return;
                        }
                    }
                })?
        };
        Ok(PlanningWorker {
            requests: Some(requests),
            results,
            stop,
            planning: false,
            thread: Some(thread),
        })
    }

    /// Hands a goal to the worker; refused while it plans another.
    pub fn plan(&mut self, request: PlanRequest) -> Result<(), WorkerError> {
        if self.planning {
            return Err(WorkerError::Busy);
        }
        self.stop.store(false, Ordering::Release);
        let sender = self.requests.as_ref().ok_or(WorkerError::Gone)?;
        sender.send(request).map_err(|_| WorkerError::Gone)?;
        self.planning = true;
        Ok(())
    }

    pub fn is_planning(&self) -> bool {
        self.planning
    }

    /// Asks the plan under way to give up before its next step (a no-op when idle).
    pub fn stop(&self) {
        if self.planning {
            self.stop.store(true, Ordering::Release);
        }
    }

    /// The plan's result once it is there (does not block).
    pub fn finished(&mut self) -> Option<Result<Result<WalkPlan, PlanError>, WorkerError>> {
        if !self.planning {
            return None;
        }
        match self.results.try_recv() {
            Ok(result) => {
                self.planning = false;
                Some(Ok(result))
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.planning = false;
                Some(Err(WorkerError::Gone))
            }
        }
    }
}

impl Drop for PlanningWorker {
    /// Stops a plan under way at its next step and waits for the thread.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        self.requests = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
