//! Routes: the fewest steps from where the arm stands to a base, found by a
//! breadth-first search over stances, every step planned by the same
//! [`Planner::plan_step`] the daemon runs for a goal, from the stance and the
//! joints the step before ends in.
use crate::stance::Stance;
use crate::step_plan::{PlanError, Planner, StepPlan};
use inchworm_kinematics::JointVector;
use inchworm_protocol::MAX_WALK_BASES;
use std::collections::{HashMap, VecDeque};
use std::time::Instant;
use thiserror::Error;

/// A route found: its steps in order (empty when an end already holds the base).
#[derive(Debug, Clone)]
pub struct Route {
    pub steps: Vec<StepPlan>,
    /// Steps planned during the search, accepted or not.
    pub plans_tried: usize,
    /// Wall-clock time of the whole search (s).
    pub search_s: f64,
    /// Wall-clock time of planning the route's own steps (s): about what
    /// the daemon takes to plan them again as a walk.
    pub steps_plan_s: f64,
}

impl Route {
    /// The bases stepped onto, in order.
    pub fn bases(&self) -> Vec<usize> {
        self.steps.iter().map(|s| s.target_base).collect()
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum RouteError {
    #[error("no route to base `{base}` ({plans} steps planned): it is reached from no base the arm can get to; the nearest of those, `{nearest}` ({distance:.3} m away), is left for it with: {reason}")]
    Unreachable {
        base: String,
        plans: usize,
        /// The reachable base nearest to `base`.
        nearest: String,
        distance: f64,
        /// Why the step from `nearest` onto `base` was refused.
        reason: Box<PlanError>,
    },
    #[error("no route to base `{base}` within {max} steps ({plans} steps planned)")]
    TooLong {
        base: String,
        max: usize,
        plans: usize,
    },
    #[error("no route to base `{base}`: the arm can take no step from where it stands ({plans} tried); the first refusal: {reason}")]
    Stuck {
        base: String,
        plans: usize,
        reason: Box<PlanError>,
    },
}

/// What identifies a node of the search: which end holds which base, and
/// the base the other end holds. The first joints and roll that reach a node
/// stand for it (a later path to the same latches is not searched again).
type Node = (usize, usize, Option<usize>);

fn node(s: &Stance) -> Node {
    (s.support.index(), s.support_base, s.swing_base)
}

/// One node reached: the stance, the joints, and the step that reached it.
struct Reached {
    stance: Stance,
    q: JointVector,
    depth: usize,
    /// Index of the node this was reached from and the step taken.
    via: Option<(usize, StepPlan, f64)>,
}

/// A planned (or refused) step and the seconds its planning took.
type Timed = (Result<StepPlan, PlanError>, f64);

impl Planner<'_> {
    /// Plans the steps from `from` onto each of `bases`, in their order. A
    /// step onto `target` (first in `bases` when asked for) is planned alone,
    /// and when it succeeds nothing else is; the others are planned on every
    /// `threads` threads (each plan is independent, and the results come back
    /// in `bases`' order, so the search is the same as one by one).
    fn plan_steps(
        &self,
        from: Stance,
        q: JointVector,
        bases: &[usize],
        target: usize,
        threads: usize,
    ) -> Vec<Timed> {
        let timed = |b: usize| -> Timed {
            let t0 = Instant::now();
            let plan = self.plan_step(from, q, b);
            (plan, t0.elapsed().as_secs_f64())
        };
        let (mut out, rest) = match bases.split_first() {
            Some((&first, rest)) if first == target => {
                let onto_target = timed(first);
                if onto_target.0.is_ok() {
                    return vec![onto_target];
                }
                (vec![onto_target], rest)
            }
            _ => (Vec::new(), bases),
        };
        // Plans differ a lot in cost (a refusal tries every latch candidate), so each
        // thread takes the next unplanned base rather than a fixed share.
        let next = std::sync::atomic::AtomicUsize::new(0);
        let mut planned: Vec<(usize, Timed)> = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads.clamp(1, rest.len().max(1)))
                .map(|_| {
                    scope.spawn(|| {
                        let mut mine = Vec::new();
                        loop {
                            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            let Some(&b) = rest.get(i) else {
                                return mine;
                            };
                            mine.push((i, timed(b)));
                        }
                    })
                })
                .collect();
            workers
                .into_iter()
                .flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        });
        planned.sort_by_key(|(i, _)| *i);
        out.extend(planned.into_iter().map(|(_, t)| t));
        out
    }

    /// The fewest steps (at most [`MAX_WALK_BASES`], a walk goal's length)
    /// from `stance` with joints `q` to a stance with an end on `target`.
    /// Ties go to the bases in world order. The steps from each stance are
    /// planned on every core the process may use.
    pub fn route(
        &self,
        stance: Stance,
        q: JointVector,
        target: usize,
    ) -> Result<Route, RouteError> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        self.route_on_threads(stance, q, target, threads)
    }

    /// [`Planner::route`] with the steps from each stance planned on
    /// `threads` threads (1: one after the other, on this thread). The route
    /// found is the same for any number.
    pub fn route_on_threads(
        &self,
        stance: Stance,
        q: JointVector,
        target: usize,
        threads: usize,
    ) -> Result<Route, RouteError> {
        let start = Instant::now();
        let done = |steps: Vec<StepPlan>, plans: usize, steps_plan_s: f64| Route {
            steps,
            plans_tried: plans,
            search_s: start.elapsed().as_secs_f64(),
            steps_plan_s,
        };
        if stance.support_base == target || stance.swing_base == Some(target) {
            return Ok(done(Vec::new(), 0, 0.0));
        }
        let mut reached = vec![Reached {
            stance,
            q,
            depth: 0,
            via: None,
        }];
        let mut index: HashMap<Node, usize> = HashMap::from([(node(&stance), 0)]);
        let mut queue = VecDeque::from([0usize]);
        let mut plans = 0;
        let mut first_refusal = None;
        // Per reached base: the refusal of the step from it onto `target`.
        let mut refused_onto_target: Vec<(usize, PlanError)> = Vec::new();
        let mut too_long = false;
        while let Some(at) = queue.pop_front() {
            let (from, q, depth) = (reached[at].stance, reached[at].q, reached[at].depth);
            if depth == MAX_WALK_BASES {
                too_long = true;
                continue;
            }
            // The target first: a step onto it ends the search.
            let order: Vec<usize> = std::iter::once(target)
                .chain((0..self.world.bases.len()).filter(|&b| b != target))
                .filter(|&b| b != from.support_base && Some(b) != from.swing_base)
                .collect();
            let planned = self.plan_steps(from, q, &order, target, threads);
            for (b, (plan, took)) in order.into_iter().zip(planned) {
                plans += 1;
                match plan {
                    Ok(step) if b == target => {
                        let mut steps = vec![step];
                        let mut plan_s = took;
                        let mut k = at;
                        while let Some((prev, step, s)) = &reached[k].via {
                            steps.push(*step);
                            plan_s += s;
                            k = *prev;
                        }
                        steps.reverse();
                        return Ok(done(steps, plans, plan_s));
                    }
                    Ok(step) => {
                        let key = node(&step.after);
                        if index.contains_key(&key) {
                            continue;
                        }
                        index.insert(key, reached.len());
                        queue.push_back(reached.len());
                        reached.push(Reached {
                            stance: step.after,
                            q: step.latch_q,
                            depth: depth + 1,
                            via: Some((at, step, took)),
                        });
                    }
                    Err(e) => {
                        if b == target {
                            refused_onto_target.push((from.support_base, e.clone()));
                        }
                        first_refusal = first_refusal.or(Some(e));
                    }
                }
            }
        }
        let base = self.world.bases[target].name.clone();
        if too_long {
            return Err(RouteError::TooLong {
                base,
                max: MAX_WALK_BASES,
                plans,
            });
        }
        if reached.len() == 1 {
            return Err(RouteError::Stuck {
                base,
                plans,
                reason: Box::new(
                    first_refusal.expect("a start with no step taken had its steps refused"),
                ),
            });
        }
        let goal = self.world.bases[target].position;
        let (from, reason) = refused_onto_target
            .into_iter()
            .min_by(|a, b| {
                let d = |i: usize| (self.world.bases[i].position - goal).norm();
                d(a.0).total_cmp(&d(b.0))
            })
            .expect("every reached support base was asked for a step onto the target");
        Err(RouteError::Unreachable {
            base,
            plans,
            nearest: self.world.bases[from].name.clone(),
            distance: (self.world.bases[from].position - goal).norm(),
            reason: Box::new(reason),
        })
    }
}
