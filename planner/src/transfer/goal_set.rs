//! From the end of the retreat to a latch: the transfer search over the
//! whole goal set, then the approach from the goal it reaches. A goal whose
//! approach cannot be followed, or from whose latch the other end could not
//! back away (the strand rule), is dropped from the goal set and the search
//! goes on with the trees it has grown.
use super::rrt_connect::{Found, GoalSearch, Moves};
use super::seed::SplitMix;
use super::shortcut::shorten;
use crate::clearance::edge::sample_keep;
use crate::clearance::{Contact, SphereCheck};
use crate::stance::Stance;
use crate::step_plan::{
    latch_pose, Candidate, MoveError, PhaseClearance, PlanError, Planner, StepPlan, StepRequest,
};
use crate::transfer_path::{TransferPath, MAX_TRANSFER_SEGMENTS};
use inchworm_kinematics::{CartesianLine, Chain, Clearance, JointVector, Pose};

/// Why a reached goal was not taken.
enum GoalRefusal {
    Approach(MoveError),
    Strands(PlanError),
}

/// The goals reached and refused so far: how many, and the first refusal of each kind.
#[derive(Default)]
struct Refusals {
    tried: usize,
    approach: Option<MoveError>,
    stranded: Option<PlanError>,
}

impl Refusals {
    fn note(&mut self, refusal: GoalRefusal) {
        self.tried += 1;
        match refusal {
            GoalRefusal::Approach(e) => self.approach = self.approach.take().or(Some(e)),
            GoalRefusal::Strands(e) => self.stranded = self.stranded.take().or(Some(e)),
        }
    }
}

impl Planner<'_> {
    /// The step through the cheapest usable goal the search reaches within
    /// its budget: straight edges to the cheapest goals first, then RRT-Connect.
    pub(crate) fn reach_goal_set(
        &self,
        request: &StepRequest,
        chain: &Chain,
        root: &Pose,
        candidates: &[Candidate],
    ) -> Result<StepPlan, PlanError> {
        let t = self.tuning;
        let base = self.base_name(request.target);
        let keep = sample_keep(t.clearance_margin, t.transfer_check_step_m);
        let exact = self.collision_model();
        let check = SphereCheck::new(&exact, self.world, *chain, root, keep);
        if let Err(c) = check.check(&request.transfer_start) {
            return Err(PlanError::TransferStartTooClose {
                base,
                link: c.link,
                obstacle: self.obstacle_name(c.obstacle),
                keep: keep.solid,
            });
        }
        let goals = self.goal_set(&check, candidates, &base, keep.solid)?;
        let goal_qs: Vec<JointVector> = goals.iter().map(|c| c.pre_q).collect();
        let moves = Moves {
            extend_rad: t.transfer_extend_rad,
            check_step_m: t.transfer_check_step_m,
        };
        let mut rng = request_seed(request);
        let mut search = GoalSearch::new(
            &check,
            &self.model.limits,
            moves,
            request.transfer_start,
            &goal_qs,
            rng.clone(),
        );
        let mut refusals = Refusals::default();
        let mut take = |found: Found, search: &mut GoalSearch, refusals: &mut Refusals| {
            let goal = found.goal;
            match self.finish_step(request, chain, root, goals[goal], found, &check, &mut rng) {
                Ok(plan) => Some(plan),
                Err(refusal) => {
                    refusals.note(refusal);
                    search.drop_goal(goal);
                    None
                }
            }
        };
        for goal in 0..goals.len().min(t.direct_goals) {
            if refusals.tried >= t.goal_tries {
                break;
            }
            if let Some(found) = search.direct(goal) {
                if let Some(plan) = take(found, &mut search, &mut refusals) {
                    return Ok(plan);
                }
            }
        }
        while search.iterations < t.transfer_iterations && refusals.tried < t.goal_tries {
            let Some(found) = search.run(t.transfer_iterations - search.iterations) else {
                break;
            };
            if let Some(plan) = take(found, &mut search, &mut refusals) {
                return Ok(plan);
            }
        }
        Err(self.no_goal_taken(request, base, refusals, goals.len()))
    }

    /// The goal set: the candidates whose pre-approach keeps clear, cheapest first; none
    /// is an error naming the first contact.
    fn goal_set<'c>(
        &self,
        check: &SphereCheck,
        candidates: &'c [Candidate],
        base: &str,
        keep: f64,
    ) -> Result<Vec<&'c Candidate>, PlanError> {
        let mut first_contact: Option<Contact> = None;
        let goals: Vec<&Candidate> = candidates
            .iter()
            .filter(|c| match check.check(&c.pre_q) {
                Ok(()) => true,
                Err(contact) => {
                    first_contact = first_contact.or(Some(contact));
                    false
                }
            })
            .collect();
        if goals.is_empty() {
            let c = first_contact.expect("candidates is never empty here");
            return Err(PlanError::GoalsBlocked {
                base: base.to_string(),
                goals: candidates.len(),
                link: c.link,
                obstacle: self.obstacle_name(c.obstacle),
                keep,
            });
        }
        Ok(goals)
    }

    /// Why no goal of the `goals` searched was taken: a stranding latch first, then a
    /// blocked approach, else no path within the budget.
    fn no_goal_taken(
        &self,
        request: &StepRequest,
        base: String,
        refusals: Refusals,
        goals: usize,
    ) -> PlanError {
        let Refusals {
            tried,
            approach,
            stranded,
        } = refusals;
        if let Some(reason) = stranded {
            return PlanError::WouldStrand {
                base,
                from: self.base_name(request.stance.support_base),
                tried,
                reason: Box::new(reason),
            };
        }
        if let Some(reason) = approach {
            return PlanError::ApproachBlocked {
                base,
                tried,
                reason,
            };
        }
        PlanError::NoTransferPath {
            base,
            iterations: self.tuning.transfer_iterations,
            goals,
        }
    }

    /// The step through `goal` reached by `found`: its approach, the strand
    /// rule, and the found path shortened and timed.
    #[allow(clippy::too_many_arguments)]
    fn finish_step(
        &self,
        request: &StepRequest,
        chain: &Chain,
        root: &Pose,
        goal: &Candidate,
        found: Found,
        check: &SphereCheck,
        rng: &mut SplitMix,
    ) -> Result<StepPlan, GoalRefusal> {
        let stance = request.stance;
        let swing = stance.swing();
        let limits = &self.model.limits;
        let exact = self.collision_model();
        let latch = latch_pose(
            &root.inverse(),
            self.world,
            request.target,
            goal.roll,
            swing,
        );
        let line = CartesianLine::new(chain.fk(&goal.pre_q), latch);
        let (approach, latch_q) = self
            .track(line, goal.lock, chain, &goal.pre_q)
            .map_err(|e| GoalRefusal::Approach(e.into()))?;
        let approach_clearance = self
            .clear(
                &exact,
                chain,
                root,
                approach.joint_path(chain, limits, &goal.pre_q, self.dt),
            )
            .map_err(GoalRefusal::Approach)?;
        let after = Stance {
            support: swing,
            support_base: request.target,
            support_roll: goal.roll,
            swing_base: Some(stance.support_base),
        };
        self.plan_retreat(after, &latch_q)
            .map_err(GoalRefusal::Strands)?;
        let mut path = found.path;
        shorten(
            check,
            self.tuning.transfer_check_step_m,
            &mut path,
            rng,
            self.tuning.shortcut_tries,
        );
        if path.len() > MAX_TRANSFER_SEGMENTS + 1 {
            return Err(GoalRefusal::Approach(MoveError::TransferTooLong {
                segments: path.len() - 1,
                max: MAX_TRANSFER_SEGMENTS,
            }));
        }
        let motion = self.motion_limits();
        let transfer = TransferPath::through(&path, &motion.joints, motion.fraction);
        Ok(StepPlan {
            target_base: request.target,
            before: stance,
            after,
            start_q: request.start_q,
            retreat: request.retreat,
            transfer,
            approach,
            latch_q,
            pre_approach_q: goal.pre_q,
            clearance: PhaseClearance {
                retreat: request.retreat_clearance,
                transfer: corner_clearance(&exact, chain, root, &path),
                approach: approach_clearance,
            },
            timing_fraction: 1.0,
        })
    }
}

/// The least exact clearance at a path's corners and the middles of its
/// edges: what a person is told the transfer passes nearest to. (The whole
/// path keeps the margin by the sphere check.)
fn corner_clearance(
    exact: &inchworm_kinematics::CollisionModel,
    chain: &Chain,
    root: &Pose,
    path: &[JointVector],
) -> Clearance {
    let middles = path.windows(2).map(|w| (w[0] + w[1]) * 0.5);
    path.iter()
        .copied()
        .chain(middles)
        .map(|q| exact.clearance(chain, root, &q))
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
        .expect("a path has two ends")
}

/// The search's generator, seeded from everything the request is: the same
/// request from the same state gives the same plan.
fn request_seed(request: &StepRequest) -> SplitMix {
    let s = &request.stance;
    let words = [
        s.support.index() as u64,
        s.support_base as u64,
        s.support_roll.to_bits(),
        s.swing_base.map_or(u64::MAX, |b| b as u64),
        request.target as u64,
    ];
    SplitMix::from_words(
        words
            .into_iter()
            .chain(request.start_q.iter().map(|v| v.to_bits())),
    )
}
