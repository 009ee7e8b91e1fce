//! Routes: the fewest steps from where the arm stands to a base, found by a
//! lazy A* over postures. Every step of a route is planned by the same
//! [`Planner::plan_step`] the daemon runs for a goal, from the stance and the
//! joints the step before ends in, so a walk of the route's bases plans the
//! same steps again.
//!
//! - A node is which end holds which base, the base the other end holds, and
//!   the [`PostureClass`] the arm holds them in (`posture`).
//! - An edge is a step from a node onto a base within the span of its support
//!   base. It costs one step; its lower bound to the target is
//!   [`SpanHops`], the hops between bases within the span (consistent, so the
//!   first route found has the fewest steps).
//! - Edges are planned lazily, only when they lead the best candidate route
//!   (lowest bound; on ties the deepest, then the base nearest the target,
//!   then world order), and each is planned once: the accepted ones become
//!   nodes, the refused ones are kept for the answer when there is no route.
mod posture;

pub use posture::{PostureClass, SpanHops};

use crate::stance::Stance;
use crate::step_plan::{PlanError, Planner, StepPlan};
use inchworm_kinematics::JointVector;
use inchworm_protocol::MAX_WALK_BASES;
use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, HashMap};
use std::time::Instant;
use thiserror::Error;

/// A route found: its steps in order (empty when an end already holds the base).
#[derive(Debug, Clone)]
pub struct Route {
    pub steps: Vec<StepPlan>,
    /// Full step plans made during the search, accepted or not.
    pub step_plans: usize,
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
    #[error("the route search for base `{base}` stopped by request ({plans} steps planned)")]
    Stopped { base: String, plans: usize },
}

/// Identifies a node: support end, support base, the other end's base, and
/// the posture class (`None` where the target is beyond every chain of spans:
/// there the search only learns which bases the arm can get to).
type NodeKey = (usize, usize, Option<usize>, Option<PostureClass>);

/// One node reached: the stance, the joints, and the step that reached it.
struct Reached {
    stance: Stance,
    q: JointVector,
    depth: usize,
    /// The node this was reached from, the step taken and its planning time (s).
    via: Option<(usize, StepPlan, f64)>,
}

/// An edge not yet planned: the step from node `from` onto `base`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Edge {
    /// Steps of the best route through this edge, at least (`usize::MAX`:
    /// no route to the target goes through it).
    bound: usize,
    /// Steps to the end of this edge.
    depth: usize,
    /// Distance from `base` to the target (m).
    toward: f64,
    from: usize,
    base: usize,
}

impl Eq for Edge {}

impl Ord for Edge {
    /// The greatest is the edge to plan next (`BinaryHeap` pops the greatest).
    fn cmp(&self, other: &Self) -> Ordering {
        Reverse(self.bound)
            .cmp(&Reverse(other.bound))
            .then(self.depth.cmp(&other.depth))
            .then(other.toward.total_cmp(&self.toward))
            .then(Reverse(self.from).cmp(&Reverse(other.from)))
            .then(Reverse(self.base).cmp(&Reverse(other.base)))
    }
}

impl PartialOrd for Edge {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The search's state: nodes, the edges left to plan, what was learned.
struct Search<'p, 'a> {
    planner: &'p Planner<'a>,
    target: usize,
    hops: SpanHops,
    nodes: Vec<Reached>,
    index: HashMap<NodeKey, usize>,
    open: BinaryHeap<Edge>,
    /// Every edge planned: accepted (the node it reached, if new) or refused.
    planned: HashMap<(usize, usize), Result<(), PlanError>>,
    plans: usize,
    too_long: bool,
    first_refusal: Option<PlanError>,
}

impl<'p, 'a> Search<'p, 'a> {
    fn key(&self, stance: &Stance, q: &JointVector) -> NodeKey {
        let posture = self
            .hops
            .from(stance.support_base)
            .map(|_| PostureClass::of(stance, q, self.planner.tuning.roll_candidates));
        (
            stance.support.index(),
            stance.support_base,
            stance.swing_base,
            posture,
        )
    }

    fn distance(&self, a: usize, b: usize) -> f64 {
        let bases = &self.planner.world.bases;
        (bases[a].position - bases[b].position).norm()
    }

    /// Adds a node unless its key is known; queues its edges.
    fn reach(&mut self, node: Reached) -> Option<usize> {
        let key = self.key(&node.stance, &node.q);
        if self.index.contains_key(&key) {
            return None;
        }
        let at = self.nodes.len();
        self.index.insert(key, at);
        let (from, depth) = (node.stance, node.depth + 1);
        self.nodes.push(node);
        for base in 0..self.planner.world.bases.len() {
            if base == from.support_base
                || Some(base) == from.swing_base
                || self.distance(from.support_base, base) > self.hops.reach
            {
                continue;
            }
            let bound = self.hops.from(base).map_or(usize::MAX, |h| depth + h);
            if depth > MAX_WALK_BASES || (bound != usize::MAX && bound > MAX_WALK_BASES) {
                self.too_long |= bound != usize::MAX;
                continue;
            }
            let toward = self.distance(base, self.target);
            self.open.push(Edge {
                bound,
                depth,
                toward,
                from: at,
                base,
            });
        }
        Some(at)
    }

    /// The route's steps back from node `at` and the step onto the target.
    fn steps_to(&self, at: usize, last: StepPlan, took: f64) -> (Vec<StepPlan>, f64) {
        let (mut steps, mut plan_s, mut k) = (vec![last], took, at);
        while let Some((prev, step, s)) = &self.nodes[k].via {
            steps.push(*step);
            plan_s += s;
            k = *prev;
        }
        steps.reverse();
        (steps, plan_s)
    }
}

impl Planner<'_> {
    /// The fewest steps (at most [`MAX_WALK_BASES`], a walk goal's length)
    /// from `stance` with joints `q` to a stance with an end on `target`.
    pub fn route(
        &self,
        stance: Stance,
        q: JointVector,
        target: usize,
    ) -> Result<Route, RouteError> {
        self.route_unless(stance, q, target, &|| false)
    }

    /// [`Planner::route`] that asks `stopped` before each step's plan and
    /// gives up with [`RouteError::Stopped`] once it answers true.
    pub fn route_unless(
        &self,
        stance: Stance,
        q: JointVector,
        target: usize,
        stopped: &dyn Fn() -> bool,
    ) -> Result<Route, RouteError> {
        let start = Instant::now();
        let done = |steps: Vec<StepPlan>, plans: usize, steps_plan_s: f64| Route {
            steps,
            step_plans: plans,
            search_s: start.elapsed().as_secs_f64(),
            steps_plan_s,
        };
        if stance.support_base == target || stance.swing_base == Some(target) {
            return Ok(done(Vec::new(), 0, 0.0));
        }
        let mut search = Search {
            planner: self,
            target,
            hops: SpanHops::toward(self, target),
            nodes: Vec::new(),
            index: HashMap::new(),
            open: BinaryHeap::new(),
            planned: HashMap::new(),
            plans: 0,
            too_long: false,
            first_refusal: None,
        };
        search.reach(Reached {
            stance,
            q,
            depth: 0,
            via: None,
        });
        while let Some(edge) = search.open.pop() {
            if stopped() {
                return Err(RouteError::Stopped {
                    base: self.world.bases[target].name.clone(),
                    plans: search.plans,
                });
            }
            let from = &search.nodes[edge.from];
            let (from_stance, from_q, depth) = (from.stance, from.q, from.depth);
            let t0 = Instant::now();
            let plan = self.plan_step(from_stance, from_q, edge.base);
            let took = t0.elapsed().as_secs_f64();
            search.plans += 1;
            match plan {
                Ok(step) if edge.base == target => {
                    let (steps, plan_s) = search.steps_to(edge.from, step, took);
                    return Ok(done(steps, search.plans, plan_s));
                }
                Ok(step) => {
                    search.planned.insert((edge.from, edge.base), Ok(()));
                    search.reach(Reached {
                        stance: step.after,
                        q: step.latch_q,
                        depth: depth + 1,
                        via: Some((edge.from, step, took)),
                    });
                }
                Err(e) => {
                    search.first_refusal = search.first_refusal.or_else(|| Some(e.clone()));
                    search.planned.insert((edge.from, edge.base), Err(e));
                }
            }
        }
        self.no_route(search, start)
    }

    /// Why there is no route, once every edge within reach was planned.
    fn no_route(&self, mut search: Search, began: Instant) -> Result<Route, RouteError> {
        let base = self.world.bases[search.target].name.clone();
        let target = search.target;
        if search.nodes.len() == 1 {
            let reason = match search.first_refusal.take() {
                Some(e) => e,
                None => {
                    // No base within the span: the step onto the target says so.
                    search.plans += 1;
                    let start = &search.nodes[0];
                    match self.plan_step(start.stance, start.q, target) {
                        Err(e) => e,
                        // Only if `within_span` let a step past the span through.
                        Ok(step) => {
                            return Ok(Route {
                                steps: vec![step],
                                step_plans: search.plans,
                                search_s: began.elapsed().as_secs_f64(),
                                steps_plan_s: 0.0,
                            })
                        }
                    }
                }
            };
            return Err(RouteError::Stuck {
                base,
                plans: search.plans,
                reason: Box::new(reason),
            });
        }
        if search.too_long {
            return Err(RouteError::TooLong {
                base,
                max: MAX_WALK_BASES,
                plans: search.plans,
            });
        }
        // The reachable support base nearest to the target (the first reached on ties),
        // and why the step from it was refused: planned in the search, or now.
        let nearest = (0..search.nodes.len())
            .min_by(|&a, &b| {
                let d = |n: usize| search.distance(search.nodes[n].stance.support_base, target);
                d(a).total_cmp(&d(b)).then(a.cmp(&b))
            })
            .expect("the start is a node");
        let support = search.nodes[nearest].stance.support_base;
        let refused = (0..search.nodes.len())
            .filter(|&n| search.nodes[n].stance.support_base == support)
            .find_map(|n| match search.planned.get(&(n, target)) {
                Some(Err(e)) => Some(e.clone()),
                _ => None,
            });
        let reason = match refused {
            Some(e) => e,
            None => {
                search.plans += 1;
                let node = &search.nodes[nearest];
                match self.plan_step(node.stance, node.q, target) {
                    Err(e) => e,
                    // Accepted only past the walk's length (the search queued it otherwise).
                    Ok(_) => {
                        return Err(RouteError::TooLong {
                            base,
                            max: MAX_WALK_BASES,
                            plans: search.plans,
                        })
                    }
                }
            }
        };
        Err(RouteError::Unreachable {
            base,
            plans: search.plans,
            nearest: self.world.bases[support].name.clone(),
            distance: search.distance(support, target),
            reason: Box::new(reason),
        })
    }
}
