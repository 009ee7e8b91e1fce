//! Planning a step before any motion: every phase of the step is solved and
//! rehearsed tick by tick, so a goal that cannot be met is rejected up front.
use crate::cartesian_track::{CartesianTrack, PathLimits, TrackError};
use crate::stance::{joint_next_to, Stance};
use crate::transfer_path::TransferPath;
use crate::tuning::StepTuning;
use inchworm_kinematics::{
    solve_closed_form, ArmEnd, ArmModel, CartesianLine, Chain, Clearance, CollisionModel, IkError,
    JointLimits, JointVector, LockedJoint, Obstacle, Pose, World, JOINTS,
};
use inchworm_protocol::MAX_WALK_BASES;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_4, TAU};

/// Rolls about the base axis the released end may turn by while it backs away.
const RETREAT_ROLLS: [f64; 3] = [0.0, FRAC_PI_4, -FRAC_PI_4];
use thiserror::Error;

/// Everything the loop needs to run one step, in the support chain's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepPlan {
    pub target_base: usize,
    pub before: Stance,
    pub after: Stance,
    pub start_q: JointVector,
    /// Present when the swing end starts latched: release, then back away.
    pub retreat: Option<CartesianTrack>,
    pub transfer: TransferPath,
    pub approach: CartesianTrack,
    /// Joints at the latch pose (the end of the approach).
    pub latch_q: JointVector,
    /// Joints at the pre-approach pose (the end of the transfer).
    pub pre_approach_q: JointVector,
    /// The least clearance each motion phase was checked with.
    pub clearance: PhaseClearance,
    /// The factor on the tuning's joint-limit fraction and accelerations the
    /// step was timed with: 1 at full speed, less for a payload
    /// (`latch_load`); the daemon's holds decelerate within it.
    pub timing_fraction: f64,
}

/// The least clearance found along each motion phase of a step (at the
/// samples the dense check looked at).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseClearance {
    /// `None` when the swing end starts free (no retreat).
    pub retreat: Option<Clearance>,
    pub transfer: Clearance,
    pub approach: Clearance,
}

impl PhaseClearance {
    /// The least of the phases.
    pub fn least(&self) -> Clearance {
        [self.retreat, Some(self.transfer), Some(self.approach)]
            .into_iter()
            .flatten()
            .min_by(|a, b| a.distance.total_cmp(&b.distance))
            .expect("transfer and approach are always there")
    }
}

impl StepPlan {
    /// Nominal duration of the motion phases (s).
    pub fn motion_duration(&self) -> f64 {
        self.retreat.map_or(0.0, |r| r.duration())
            + self.transfer.duration()
            + self.approach.duration()
    }
}

/// Up to [`MAX_WALK_BASES`] steps, fixed size so it can cross to the loop without allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkPlan {
    steps: [Option<StepPlan>; MAX_WALK_BASES],
    len: usize,
}

impl WalkPlan {
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    pub fn step(&self, i: usize) -> Option<&StepPlan> {
        self.steps.get(i).and_then(|s| s.as_ref())
    }
    pub fn last(&self) -> Option<&StepPlan> {
        self.len.checked_sub(1).and_then(|i| self.step(i))
    }
}

/// Why one Cartesian move or transfer of a step cannot be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MoveError {
    #[error(transparent)]
    Track(#[from] TrackError),
    #[error("link {link} comes within {distance:.4} m of {obstacle} (margin {margin:.4} m)")]
    TooClose {
        link: usize,
        obstacle: String,
        distance: f64,
        margin: f64,
    },
    #[error("the transfer found has {segments} segments after shortening, more than the {max} a plan holds")]
    TransferTooLong { segments: usize, max: usize },
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    #[error("unknown base `{name}` (bases: {known})")]
    UnknownBase { name: String, known: String },
    #[error("base `{base}` is occupied by the support end")]
    OccupiedBySupport { base: String },
    #[error("the swing end is already latched on base `{base}`")]
    AlreadyThere { base: String },
    #[error("base `{base}` is out of reach from base `{from}`: {distance:.3} m away, the arm reaches {reach:.3} m (its span)")]
    BeyondSpan {
        base: String,
        from: String,
        distance: f64,
        reach: f64,
    },
    #[error("base `{base}` is out of reach from base `{from}`: {reason}")]
    OutOfReach {
        base: String,
        from: String,
        reason: IkError,
    },
    #[error("cannot back away from base `{base}` ({tried} ways tried: joint 1 or joint 7 locked, turning 0 or ±45° about the base axis): {reason}")]
    RetreatBlocked {
        base: String,
        tried: usize,
        reason: MoveError,
    },
    #[error("no approach to base `{base}` can be followed ({tried} latch poses tried over rolls, locked-joint values and IK branches): {reason}")]
    ApproachBlocked {
        base: String,
        tried: usize,
        reason: MoveError,
    },
    #[error("stepping onto base `{base}` would strand the arm: from there the end on base `{from}` cannot back away ({tried} latch poses tried): {reason}")]
    WouldStrand {
        base: String,
        from: String,
        tried: usize,
        reason: Box<PlanError>,
    },
    #[error("every one of the {goals} pre-approach configurations for base `{base}` (over rolls, locked-joint values and IK branches) is in collision: the cheapest brings link {link} within {keep:.4} m of {obstacle}")]
    GoalsBlocked {
        base: String,
        goals: usize,
        link: usize,
        obstacle: String,
        /// The clearance the search's samples keep (m): the margin plus half the check step.
        keep: f64,
    },
    #[error("the arm cannot start the transfer to base `{base}`: after the retreat link {link} is within {keep:.4} m of {obstacle} (the search keeps the margin plus half its check step)")]
    TransferStartTooClose {
        base: String,
        link: usize,
        obstacle: String,
        keep: f64,
    },
    #[error("no transfer to base `{base}` found within the search budget ({iterations} iterations of RRT-Connect toward {goals} clear pre-approach configurations)")]
    NoTransferPath {
        base: String,
        iterations: usize,
        goals: usize,
    },
    #[error("a walk takes 1 to {max} bases, got {count}")]
    WalkLength { count: usize, max: usize },
    /// The caller's stop check answered true between two steps' plans.
    #[error("stopped by request")]
    Stopped,
    #[error(transparent)]
    PayloadTooHeavy(#[from] crate::latch_load::PayloadTooHeavy),
}

/// The limits a step's motion is timed with: each joint's velocity and
/// acceleration limit times `fraction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    pub joints: [JointLimits; JOINTS],
    pub fraction: f64,
}

/// What the planner needs to know of the arm and the station.
pub struct Planner<'a> {
    pub model: &'a ArmModel,
    pub world: &'a World,
    pub tuning: &'a StepTuning,
    /// Tick period (s): rehearsals run at the loop's rate.
    pub dt: f64,
}

/// How many base names an unknown-base refusal lists before it says how many more.
const KNOWN_BASES_LISTED: usize = 8;

/// The base names a person reads in an unknown-base refusal: the first
/// [`KNOWN_BASES_LISTED`], then a count, so a station of thousands of bases still
/// gives a reason that fits the status reply.
fn known_bases(bases: &[inchworm_kinematics::Base]) -> String {
    let mut listed = bases
        .iter()
        .take(KNOWN_BASES_LISTED)
        .map(|b| b.name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    if bases.len() > KNOWN_BASES_LISTED {
        listed.push_str(&format!(" and {} more", bases.len() - KNOWN_BASES_LISTED));
    }
    listed
}

impl Planner<'_> {
    pub(crate) fn base_name(&self, i: usize) -> String {
        self.world.bases[i].name.clone()
    }

    /// Resolves base names to indices, refusing unknown names.
    pub fn resolve(&self, name: &str) -> Result<usize, PlanError> {
        self.world
            .base_index(name)
            .ok_or_else(|| PlanError::UnknownBase {
                name: name.to_string(),
                known: known_bases(&self.world.bases),
            })
    }

    /// Plans the steps to `targets` in order, each from where the one before ends.
    pub fn plan_walk(
        &self,
        stance: Stance,
        q: JointVector,
        targets: &[usize],
    ) -> Result<WalkPlan, PlanError> {
        self.plan_walk_unless(stance, q, targets, &|| false)
    }

    /// [`Planner::plan_walk`] that asks `stopped` before each step's plan and
    /// gives up with [`PlanError::Stopped`] once it answers true.
    pub fn plan_walk_unless(
        &self,
        stance: Stance,
        q: JointVector,
        targets: &[usize],
        stopped: &dyn Fn() -> bool,
    ) -> Result<WalkPlan, PlanError> {
        if targets.is_empty() || targets.len() > MAX_WALK_BASES {
            return Err(PlanError::WalkLength {
                count: targets.len(),
                max: MAX_WALK_BASES,
            });
        }
        let mut plan = WalkPlan {
            steps: [None; MAX_WALK_BASES],
            len: 0,
        };
        let (mut stance, mut q) = (stance, q);
        for &target in targets {
            if stopped() {
                return Err(PlanError::Stopped);
            }
            let step = self.plan_step(stance, q, target)?;
            stance = step.after;
            q = step.latch_q;
            plan.steps[plan.len] = Some(step);
            plan.len += 1;
        }
        Ok(plan)
    }

    /// Plans one step of the swing end onto `target`, timed for the payload
    /// (`latch_load`: slowed so that it keeps the support latch within its
    /// rating, or refused).
    pub fn plan_step(
        &self,
        stance: Stance,
        q: JointVector,
        target: usize,
    ) -> Result<StepPlan, PlanError> {
        crate::latch_load::timed_for_payload(self, |planner| {
            planner.plan_step_at_its_tuning(stance, q, target)
        })
    }

    /// Plans one step of the swing end onto `target` at this planner's tuning.
    fn plan_step_at_its_tuning(
        &self,
        stance: Stance,
        q: JointVector,
        target: usize,
    ) -> Result<StepPlan, PlanError> {
        if target == stance.support_base {
            return Err(PlanError::OccupiedBySupport {
                base: self.base_name(target),
            });
        }
        if stance.swing_base == Some(target) {
            return Err(PlanError::AlreadyThere {
                base: self.base_name(target),
            });
        }
        self.within_span(stance.support_base, target)?;
        let chain = Chain::new(self.model, stance.support);
        let limits = &self.model.limits;
        let root = stance.root_in_world(self.world);
        let root_inv = root.inverse();
        let lock_index = joint_next_to(stance.support);
        let t = self.tuning;

        let (retreat, retreat_clearance, transfer_start) = match self.plan_retreat(stance, &q)? {
            Some((track, q_after, c)) => (Some(track), Some(c), q_after),
            None => (None, None, q),
        };

        // Candidate latch poses: rolls about the target axis, and values of the locked joint.
        let base = &self.world.bases[target];
        let axis = root_inv.rotation * base.axis.into_inner();
        let swing = stance.swing();
        // Either end joint may be the locked one; (joint index, lock constructor).
        let lock_kinds: [(usize, LockAt); 2] = [
            (lock_index, LockedJoint::Base),
            (joint_next_to(swing), LockedJoint::Tip),
        ];
        let mut candidates: Vec<Candidate> = Vec::new();
        let mut first_error = None;
        for r in 0..t.roll_candidates.max(1) {
            let roll = TAU * r as f64 / t.roll_candidates.max(1) as f64;
            let latch = latch_pose(&root_inv, self.world, target, roll, swing);
            let pre = translated(&latch, axis * t.approach_distance);
            for (joint, lock_at) in lock_kinds {
                for k in 0..t.lock_candidates.max(1) {
                    let turn = TAU * k as f64 / t.lock_candidates.max(1) as f64;
                    let Some(value) = turned_within(transfer_start[joint], turn, &limits[joint])
                    else {
                        continue;
                    };
                    match solve_closed_form(&chain, limits, &pre, lock_at(value)) {
                        Ok(solutions) => {
                            for q in solutions.as_slice() {
                                candidates.push(Candidate {
                                    cost: self.transfer_cost(&transfer_start, q),
                                    roll,
                                    pre_q: *q,
                                    lock: lock_at(q[joint]),
                                });
                            }
                        }
                        Err(e) => first_error = first_error.or(Some(e)),
                    }
                }
            }
        }
        if candidates.is_empty() {
            return Err(PlanError::OutOfReach {
                base: base.name.clone(),
                from: self.base_name(stance.support_base),
                reason: first_error.unwrap_or(IkError::NotFinite),
            });
        }
        candidates.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        let request = StepRequest {
            stance,
            start_q: q,
            target,
            retreat,
            retreat_clearance,
            transfer_start,
        };
        self.reach_goal_set(&request, &chain, &root, &candidates)
    }

    /// Refuses a target farther from the support base than the arm's span:
    /// no latch pose there can be solved.
    pub fn within_span(&self, from: usize, target: usize) -> Result<(), PlanError> {
        let (a, b) = (&self.world.bases[from], &self.world.bases[target]);
        let distance = (b.position - a.position).norm();
        // The ends' distance with every joint at zero is within the span:
        // closer than that needs no search for the span itself.
        let straight = Chain::new(self.model, ArmEnd::End0)
            .fk(&JointVector::zeros())
            .translation
            .vector
            .norm();
        if distance <= straight {
            return Ok(());
        }
        let reach = self.model.span();
        if distance > reach {
            return Err(PlanError::BeyondSpan {
                base: b.name.clone(),
                from: a.name.clone(),
                distance,
                reach,
            });
        }
        Ok(())
    }

    /// Release and retreat along the axis of the base the swing end leaves:
    /// the track, the joints at its end and its least clearance, `None` when
    /// the swing end is free. A stance from which this fails strands the arm.
    pub fn plan_retreat(
        &self,
        stance: Stance,
        q: &JointVector,
    ) -> Result<Option<(CartesianTrack, JointVector, Clearance)>, PlanError> {
        let Some(from) = stance.swing_base else {
            return Ok(None);
        };
        let chain = Chain::new(self.model, stance.support);
        let root = stance.root_in_world(self.world);
        let axis = root.inverse().rotation * self.world.bases[from].axis.into_inner();
        self.retreat(&chain, &root, q, axis, stance)
            .map(Some)
            .map_err(|(tried, reason)| PlanError::RetreatBlocked {
                base: self.base_name(from),
                tried,
                reason,
            })
    }

    /// Backs the swing end away from its base along `axis` (support frame),
    /// trying each locked end joint and each turn about the axis in order;
    /// the first that can be followed wins. On failure: how many were tried
    /// and the first one's reason.
    fn retreat(
        &self,
        chain: &Chain,
        root: &Pose,
        q: &JointVector,
        axis: Vector3<f64>,
        stance: Stance,
    ) -> Result<(CartesianTrack, JointVector, Clearance), (usize, MoveError)> {
        let clearance = self.collision_model();
        let start = chain.fk(q);
        let locks = [
            LockedJoint::Base(q[joint_next_to(stance.support)]),
            LockedJoint::Tip(q[joint_next_to(stance.swing())]),
        ];
        let unit = Unit::new_normalize(axis);
        let mut first_failure = None;
        let mut tried = 0;
        for roll in RETREAT_ROLLS {
            let turn = UnitQuaternion::from_axis_angle(&unit, roll);
            let mut end = translated(&start, axis * self.tuning.retreat_distance);
            end.rotation = turn * end.rotation;
            for lock in locks {
                tried += 1;
                let found = self
                    .track(CartesianLine::new(start, end), lock, chain, q)
                    .map_err(MoveError::from)
                    .and_then(|(track, end_q)| {
                        let path = track.joint_path(chain, &self.model.limits, q, self.dt);
                        let least = self.clear(&clearance, chain, root, path)?;
                        Ok((track, end_q, least))
                    });
                match found {
                    Ok(found) => return Ok(found),
                    Err(e) => first_failure = first_failure.or(Some(e)),
                }
            }
        }
        Err((
            tried,
            first_failure.expect("at least one retreat was tried"),
        ))
    }

    /// A timed, rehearsed Cartesian move from `q` along `line`.
    pub(crate) fn track(
        &self,
        line: CartesianLine,
        lock: LockedJoint,
        chain: &Chain,
        q: &JointVector,
    ) -> Result<(CartesianTrack, JointVector), TrackError> {
        CartesianTrack::plan(
            line,
            lock,
            chain,
            &self.model.limits,
            q,
            &self.path_limits(),
            self.dt,
        )
    }

    /// The collision model the planner measures clearances with (its face standoff).
    pub fn collision_model(&self) -> CollisionModel {
        CollisionModel::new(self.model, self.world, self.tuning.face_standoff)
    }

    /// The obstacle a clearance was measured to, for a person: a solid by name or a link.
    pub fn obstacle_name(&self, obstacle: Obstacle) -> String {
        match obstacle {
            Obstacle::Solid(i) => format!("solid `{}`", self.world.solids[i].name),
            Obstacle::Link(l) => format!("link {l}"),
        }
    }

    /// Checks a joint path densely against the solids and the arm itself.
    fn sweep(
        &self,
        model: &CollisionModel,
        chain: &Chain,
        root: &Pose,
        path: impl IntoIterator<Item = JointVector>,
    ) -> Result<Clearance, Clearance> {
        let margin = self.tuning.clearance_margin;
        model.sweep(chain, root, path, margin, 0.5 * margin)
    }

    pub(crate) fn clear(
        &self,
        model: &CollisionModel,
        chain: &Chain,
        root: &Pose,
        path: impl IntoIterator<Item = JointVector>,
    ) -> Result<Clearance, MoveError> {
        self.sweep(model, chain, root, path)
            .map_err(|c| MoveError::TooClose {
                link: c.link,
                obstacle: self.obstacle_name(c.obstacle),
                distance: c.distance,
                margin: self.tuning.clearance_margin,
            })
    }

    /// The joint limits and the fraction of them every motion phase of a
    /// step (retreat, transfer, approach) is timed with: the one place that
    /// decides how fast a step moves. A payload's step is planned again with
    /// a slowed tuning (`latch_load::timed_for_payload`), which reaches here.
    pub fn motion_limits(&self) -> MotionLimits {
        MotionLimits {
            joints: self.model.limits,
            fraction: self.tuning.joint_limit_fraction,
        }
    }

    fn path_limits(&self) -> PathLimits {
        let t = self.tuning;
        PathLimits {
            speed: t.cartesian_speed,
            acceleration: t.cartesian_acceleration,
            angular_speed: t.angular_speed,
            angular_acceleration: t.angular_acceleration,
            joint_fraction: self.motion_limits().fraction,
            max_duration: t.max_cartesian_duration_s,
        }
    }

    /// Slowest joint's travel time at full speed: a proxy for the transfer's duration.
    fn transfer_cost(&self, from: &JointVector, to: &JointVector) -> f64 {
        (0..from.len())
            .map(|i| (to[i] - from[i]).abs() / self.model.limits[i].max_velocity)
            .fold(0.0, f64::max)
    }
}

/// Makes the lock of one end joint at a value.
type LockAt = fn(f64) -> LockedJoint;

/// A pre-approach pose solved in closed form, with what produced it: one
/// configuration of the transfer's goal set.
pub(crate) struct Candidate {
    /// Slowest joint's travel from the transfer start (s at full speed).
    pub(crate) cost: f64,
    /// Roll of the latch about the target axis (rad).
    pub(crate) roll: f64,
    pub(crate) pre_q: JointVector,
    /// The end joint held during the approach, at its value in `pre_q`.
    pub(crate) lock: LockedJoint,
}

/// What a step starts from, passed to the transfer search.
pub(crate) struct StepRequest {
    pub(crate) stance: Stance,
    pub(crate) start_q: JointVector,
    pub(crate) target: usize,
    pub(crate) retreat: Option<CartesianTrack>,
    pub(crate) retreat_clearance: Option<Clearance>,
    /// Joints at the end of the retreat (the start when the swing end is free).
    pub(crate) transfer_start: JointVector,
}

/// Pose of the swing end's frame, latched on `target` with `roll`, in the support chain's frame.
pub(crate) fn latch_pose(
    root_inv: &Pose,
    world: &World,
    target: usize,
    roll: f64,
    swing: ArmEnd,
) -> Pose {
    root_inv * world.bases[target].frame(roll) * swing.latch_offset()
}

/// `value` turned by `turn` (rad), shifted by a whole turn if that brings it
/// inside the joint's limits; `None` when neither fits.
fn turned_within(value: f64, turn: f64, limits: &JointLimits) -> Option<f64> {
    let turned = value + (turn + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
    [turned, turned - TAU, turned + TAU]
        .into_iter()
        .find(|v| (limits.min..=limits.max).contains(v))
}

fn translated(pose: &Pose, by: Vector3<f64>) -> Pose {
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + by),
        pose.rotation,
    )
}
