//! Planning a step before any motion: every phase of the step is solved and
//! rehearsed tick by tick, so a goal that cannot be met is rejected up front.
use crate::cartesian_track::{CartesianTrack, RehearsalFailure};
use crate::stance::{joint_next_to, Stance};
use crate::tuning::StepTuning;
use inchworm_kinematics::{
    solve_closed_form, ArmEnd, ArmModel, CartesianQuintic, Chain, IkError, JointQuintic,
    JointState, JointVector, LockedJoint, Pose, World,
};
use inchworm_protocol::MAX_WALK_BASES;
use nalgebra::{Isometry3, Translation3, Vector3};
use std::f64::consts::TAU;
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
    pub transfer: JointQuintic,
    pub approach: CartesianTrack,
    /// Joints at the latch pose (the end of the approach).
    pub latch_q: JointVector,
    /// Joints at the pre-approach pose (the end of the transfer).
    pub pre_approach_q: JointVector,
}

impl StepPlan {
    /// Nominal duration of the motion phases (s).
    pub fn motion_duration(&self) -> f64 {
        self.retreat.map_or(0.0, |r| r.segment.duration())
            + self.transfer.duration
            + self.approach.segment.duration()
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
    #[error("cannot back away from base `{base}`: at t = {t:.3} s: {reason}")]
    RetreatBlocked {
        base: String,
        t: f64,
        reason: IkError,
    },
    #[error("no approach to base `{base}` can be followed: at t = {t:.3} s: {reason}")]
    ApproachBlocked {
        base: String,
        t: f64,
        reason: IkError,
    },
    #[error("a walk takes 1 to {max} bases, got {count}")]
    WalkLength { count: usize, max: usize },
}

/// What the planner needs to know of the arm and the station.
pub struct Planner<'a> {
    pub model: &'a ArmModel,
    pub world: &'a World,
    pub tuning: &'a StepTuning,
    /// Tick period (s): rehearsals run at the loop's rate.
    pub dt: f64,
}

impl Planner<'_> {
    fn base_name(&self, i: usize) -> String {
        self.world.bases[i].name.clone()
    }

    /// Resolves base names to indices, refusing unknown names.
    pub fn resolve(&self, name: &str) -> Result<usize, PlanError> {
        self.world
            .base_index(name)
            .ok_or_else(|| PlanError::UnknownBase {
                name: name.to_string(),
                known: self
                    .world
                    .bases
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Plans the steps to `targets` in order, each from where the one before ends.
    pub fn plan_walk(
        &self,
        stance: Stance,
        q: JointVector,
        targets: &[usize],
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
            let step = self.plan_step(stance, q, target)?;
            stance = step.after;
            q = step.latch_q;
            plan.steps[plan.len] = Some(step);
            plan.len += 1;
        }
        Ok(plan)
    }

    /// Plans one step of the swing end onto `target`.
    pub fn plan_step(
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
        let chain = Chain::new(self.model, stance.support);
        let limits = &self.model.limits;
        let root = stance.root_in_world(self.world);
        let root_inv = root.inverse();
        let lock_index = joint_next_to(stance.support);
        let t = self.tuning;

        // Release and retreat along the axis of the base the swing end leaves.
        let (retreat, transfer_start) = match stance.swing_base {
            Some(from) => {
                let axis = root_inv.rotation * self.world.bases[from].axis.into_inner();
                let start = chain.fk(&q);
                let end = translated(&start, axis * t.retreat_distance);
                let segment = self.cartesian(start, end);
                let track = CartesianTrack::new(segment, LockedJoint::Base(q[lock_index]));
                let q_after = track.rehearse(&chain, limits, &q, self.dt).map_err(
                    |RehearsalFailure { t, error }| PlanError::RetreatBlocked {
                        base: self.base_name(from),
                        t,
                        reason: error,
                    },
                )?;
                (Some(track), q_after)
            }
            None => (None, q),
        };

        // Candidate latch poses: rolls about the target axis, and values of the locked joint.
        let base = &self.world.bases[target];
        let axis = root_inv.rotation * base.axis.into_inner();
        let swing = stance.swing();
        let mut candidates: Vec<(f64, f64, JointVector)> = Vec::new();
        let mut last_error = IkError::OutOfReach {
            distance: f64::NAN,
            min_reach: 0.0,
            max_reach: 0.0,
        };
        for r in 0..t.roll_candidates.max(1) {
            let roll = TAU * r as f64 / t.roll_candidates.max(1) as f64;
            let latch = latch_pose(&root_inv, self.world, target, roll, swing);
            let pre = translated(&latch, axis * t.approach_distance);
            for k in 0..t.lock_candidates.max(1) {
                let lock =
                    transfer_start[lock_index] + TAU * k as f64 / t.lock_candidates.max(1) as f64;
                match solve_closed_form(&chain, limits, &pre, LockedJoint::Base(lock)) {
                    Ok(solutions) => {
                        for s in solutions.as_slice() {
                            candidates.push((self.transfer_cost(&transfer_start, s), roll, *s));
                        }
                    }
                    Err(e) => last_error = e,
                }
            }
        }
        if candidates.is_empty() {
            let from = &self.world.bases[stance.support_base];
            let distance = (base.position - from.position).norm();
            let reach = self.model.span();
            if distance > reach {
                return Err(PlanError::BeyondSpan {
                    base: base.name.clone(),
                    from: from.name.clone(),
                    distance,
                    reach,
                });
            }
            return Err(PlanError::OutOfReach {
                base: base.name.clone(),
                from: self.base_name(stance.support_base),
                reason: last_error,
            });
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));

        // The cheapest candidate whose approach can be followed tick by tick.
        let mut blocked = None;
        for (_, roll, pre_q) in candidates.iter().take(24) {
            let latch = latch_pose(&root_inv, self.world, target, *roll, swing);
            let pre = chain.fk(pre_q);
            let track = CartesianTrack::new(
                self.cartesian(pre, latch),
                LockedJoint::Base(pre_q[lock_index]),
            );
            match track.rehearse(&chain, limits, pre_q, self.dt) {
                Ok(latch_q) => {
                    let transfer = JointQuintic::shortest(
                        &JointState::at_rest(transfer_start),
                        &JointState::at_rest(*pre_q),
                        limits,
                        t.joint_limit_fraction,
                    );
                    let after = Stance {
                        support: swing,
                        support_base: target,
                        support_roll: *roll,
                        swing_base: Some(stance.support_base),
                    };
                    return Ok(StepPlan {
                        target_base: target,
                        before: stance,
                        after,
                        start_q: q,
                        retreat,
                        transfer,
                        approach: track,
                        latch_q,
                        pre_approach_q: *pre_q,
                    });
                }
                Err(f) => blocked = blocked.or(Some(f)),
            }
        }
        let f = blocked.expect("at least one candidate was tried");
        Err(PlanError::ApproachBlocked {
            base: base.name.clone(),
            t: f.t,
            reason: f.error,
        })
    }

    fn cartesian(&self, start: Pose, end: Pose) -> CartesianQuintic {
        let t = self.tuning;
        CartesianQuintic::shortest(
            start,
            end,
            t.cartesian_speed,
            t.cartesian_acceleration,
            t.angular_speed,
            t.angular_acceleration,
        )
    }

    /// Slowest joint's travel time at full speed: a proxy for the transfer's duration.
    fn transfer_cost(&self, from: &JointVector, to: &JointVector) -> f64 {
        (0..from.len())
            .map(|i| (to[i] - from[i]).abs() / self.model.limits[i].max_velocity)
            .fold(0.0, f64::max)
    }
}

/// Pose of the swing end's frame, latched on `target` with `roll`, in the support chain's frame.
fn latch_pose(root_inv: &Pose, world: &World, target: usize, roll: f64, swing: ArmEnd) -> Pose {
    root_inv * world.bases[target].frame(roll) * swing.latch_offset()
}

fn translated(pose: &Pose, by: Vector3<f64>) -> Pose {
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + by),
        pose.rotation,
    )
}
