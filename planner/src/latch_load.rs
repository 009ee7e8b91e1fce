//! The latch-load rule: a step carrying a payload is slowed (lower velocity
//! and acceleration along the same path) until the load the payload puts on
//! the support latch stays within a margin of the latch's rating; a payload
//! no admissible slowing brings within it is refused, naming the load.
//!
//! The load is measured on the planned step itself: the payload (a point
//! mass at end 1's frame, as the arm file and the physics backend have it)
//! is followed through every phase's joint path at the loop's rate, and its
//! acceleration in the support's frame (fixed to the station while the
//! support holds) gives the force `m a` and the torque `r x m a` about the
//! latch. Slowing a path's timing by `k` scales every acceleration along it
//! (tangential and centripetal) by `k^2`, so one measurement at full speed
//! tells how slow the step must go. The links' own inertia is left to the
//! margin (the default arm's 4 kg against the payload's tens to thousands).
//!
//! The motors are held to the same account: the torque each joint must give
//! to accelerate the payload along the plan (`J^T m a`, from the same samples)
//! stays within [`MOTOR_LOAD_MARGIN`] of [`MOTOR_TORQUE_RATING_NM`], so a motor
//! always has torque left to catch up with a lagging arm or to stop it. A step
//! the latch could carry but the motors could not follow (the motors saturate,
//! the payload runs away from the setpoint, and the hold that follows tears
//! the latch) is slowed by this term.
//!
//! A hold uses the same bound: the daemon's fault holds decelerate each joint
//! within the acceleration the step was timed with ([`StepPlan::timing_fraction`]),
//! from a speed the step never exceeds, so a hold's payload load is within
//! the step's, and a step whose hold could not keep within the rating is
//! never accepted.
use crate::step_plan::{PlanError, Planner, StepPlan};
use crate::tuning::StepTuning;
use inchworm_kinematics::{jacobian, ArmEnd, Chain, JointLimits, JointVector, JOINTS};
use nalgebra::Vector3;
use thiserror::Error;

pub use inchworm_kinematics::electromagnet::{LatchLoad, LATCH_RATING};

/// Fraction of [`LATCH_RATING`] a planned step's payload may load the
/// latch with: the rest is for what the rule leaves out (the links' inertia,
/// a tracking transient, a hold that starts from a lagging arm).
pub const LATCH_LOAD_MARGIN: f64 = 0.5;

/// The peak torque each joint motor gives (N m): a compact harmonic-drive
/// joint's. The physics backend's motors saturate at exactly this.
pub const MOTOR_TORQUE_RATING_NM: f64 = 30.0;

/// Fraction of [`MOTOR_TORQUE_RATING_NM`] the payload's planned acceleration
/// may take from any joint: the rest is for catching up with a lagging arm
/// and for stopping it in a hold.
pub const MOTOR_LOAD_MARGIN: f64 = 0.5;

/// What a payload asks of the arm along a step: the load on the support
/// latch and the largest torque any joint must give to carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadLoad {
    pub latch: LatchLoad,
    pub motor_torque_nm: f64,
}

impl PayloadLoad {
    const NONE: PayloadLoad = PayloadLoad {
        latch: LatchLoad {
            force_n: 0.0,
            torque_nm: 0.0,
        },
        motor_torque_nm: 0.0,
    };

    /// How far beyond its margin the load goes on the latch or on a motor,
    /// whichever is more: at most 1 when the step may go at this timing.
    pub fn use_of_margins(&self) -> f64 {
        (self.latch.fraction_of(&LATCH_RATING) / LATCH_LOAD_MARGIN)
            .max(self.motor_torque_nm / MOTOR_TORQUE_RATING_NM / MOTOR_LOAD_MARGIN)
    }

    fn max(self, other: PayloadLoad) -> PayloadLoad {
        PayloadLoad {
            latch: self.latch.max(other.latch),
            motor_torque_nm: self.motor_torque_nm.max(other.motor_torque_nm),
        }
    }
}

/// The slowest a step may be timed, as a fraction of the joint-limit fraction
/// it is planned with at full speed (accelerations scale with it, speeds at
/// least as much). Slower than this a 5 cm approach takes tens of seconds
/// (the planner's crawl limit is 20 s) and a transfer minutes: a payload
/// that needs it is refused rather than walked.
pub const SLOWEST_TIMING_FRACTION: f64 = 0.01;

/// A payload no admissible slowing keeps within the latch's rating.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("a payload of {payload_kg:.0} kg loads the support latch with {force_n:.0} N and {torque_nm:.0} N m, and a joint motor with {motor_torque_nm:.0} N m, at full speed; within {margin:.0}% of the latch's rating ({rated_force_n:.0} N, {rated_torque_nm:.0} N m) and {motor_margin:.0}% of the motors' ({rated_motor_nm:.0} N m) the step would have to go below {slowest:.2} of its timing")]
pub struct PayloadTooHeavy {
    pub payload_kg: f64,
    pub force_n: f64,
    pub torque_nm: f64,
    pub motor_torque_nm: f64,
    pub margin: f64,
    pub rated_force_n: f64,
    pub rated_torque_nm: f64,
    pub motor_margin: f64,
    pub rated_motor_nm: f64,
    pub slowest: f64,
}

/// The peak load a `payload_kg` point mass at end 1 puts on the latch of
/// `support` and on the joint motors along `path` (joints every `dt`, in
/// `chain`, rooted at the support). Zero when end 1 is the support (the
/// payload sits on the latch).
pub fn payload_load(
    chain: &Chain,
    support: ArmEnd,
    payload_kg: f64,
    path: impl IntoIterator<Item = JointVector>,
    dt: f64,
) -> PayloadLoad {
    let mut peak = PayloadLoad::NONE;
    if payload_kg <= 0.0 || support == ArmEnd::End1 {
        return peak;
    }
    let mut window: [Option<(JointVector, Vector3<f64>)>; 2] = [None, None];
    for q in path {
        let p = chain.fk(&q).translation.vector;
        if let [Some((_, a)), Some((q_mid, b))] = window {
            let acceleration = (p - 2.0 * b + a) / (dt * dt);
            let force = acceleration * payload_kg;
            // The torque each joint gives to push the payload with `force`.
            let torques = jacobian(chain, &q_mid).fixed_rows::<3>(0).transpose() * force;
            peak = peak.max(PayloadLoad {
                latch: LatchLoad {
                    force_n: force.norm(),
                    torque_nm: b.cross(&force).norm(),
                },
                motor_torque_nm: torques.amax(),
            });
        }
        window = [window[1], Some((q, p))];
    }
    peak
}

/// The peak payload load along every motion phase of `step`.
pub fn step_load(
    chain: &Chain,
    limits: &[JointLimits; JOINTS],
    payload_kg: f64,
    step: &StepPlan,
    dt: f64,
) -> PayloadLoad {
    let support = step.before.support;
    let load = |path: Vec<JointVector>| payload_load(chain, support, payload_kg, path, dt);
    let retreat = step
        .retreat
        .map(|r| r.joint_path(chain, limits, &step.start_q, dt))
        .unwrap_or_default();
    let approach = step
        .approach
        .joint_path(chain, limits, &step.pre_approach_q, dt);
    load(retreat)
        .max(load(step.transfer.samples(dt).collect()))
        .max(load(approach))
}

/// A step planned by `plan` (at the planner's tuning), timed for the payload:
/// measured at full speed and, when the payload loads the latch beyond the
/// margin, planned again with [`slowed`] tuning; refused when no admissible
/// slowing is enough. The one place a step's timing meets the payload.
pub fn timed_for_payload(
    planner: &Planner,
    plan: impl Fn(&Planner) -> Result<StepPlan, PlanError>,
) -> Result<StepPlan, PlanError> {
    let step = plan(planner)?;
    let payload_kg = planner.model.payload_kg;
    if payload_kg <= 0.0 {
        return Ok(step);
    }
    let chain = Chain::new(planner.model, step.before.support);
    let limits = &planner.model.limits;
    let at_full_speed = step_load(&chain, limits, payload_kg, &step, planner.dt);
    let fraction = timing_fraction(at_full_speed, payload_kg)?;
    if fraction >= 1.0 {
        return Ok(step);
    }
    let tuning = slowed(planner.tuning, fraction);
    let slow = Planner {
        tuning: &tuning,
        ..*planner
    };
    let mut step = plan(&slow)?;
    step.timing_fraction = fraction;
    Ok(step)
}

/// How much slower than `tuning` a step whose payload load at full speed is
/// `at_full_speed` must be timed: the factor on its joint-limit fraction and
/// Cartesian accelerations (speeds get its square root), 1 when none is
/// needed; refused below [`SLOWEST_TIMING_FRACTION`]. The latch's and the
/// motors' margins both bound it, and the tighter one sets it.
pub fn timing_fraction(
    at_full_speed: PayloadLoad,
    payload_kg: f64,
) -> Result<f64, PayloadTooHeavy> {
    let used = at_full_speed.use_of_margins();
    if used <= 1.0 {
        return Ok(1.0);
    }
    // 1% under the margin: a path timed exactly at it lands on it, give or
    // take the sampling.
    let fraction = 0.99 / used;
    if fraction < SLOWEST_TIMING_FRACTION {
        return Err(PayloadTooHeavy {
            payload_kg,
            force_n: at_full_speed.latch.force_n,
            torque_nm: at_full_speed.latch.torque_nm,
            motor_torque_nm: at_full_speed.motor_torque_nm,
            margin: LATCH_LOAD_MARGIN * 100.0,
            rated_force_n: LATCH_RATING.force_n,
            rated_torque_nm: LATCH_RATING.torque_nm,
            motor_margin: MOTOR_LOAD_MARGIN * 100.0,
            rated_motor_nm: MOTOR_TORQUE_RATING_NM,
            slowest: SLOWEST_TIMING_FRACTION,
        });
    }
    Ok(fraction)
}

/// `tuning` slowed by `fraction` (from [`timing_fraction`]): accelerations,
/// Cartesian and joint, times `fraction`; speeds times its square root
/// (the joint-limit fraction bounds both, so joint speeds go down by
/// `fraction` too, which only errs on the slow side).
pub fn slowed(tuning: &StepTuning, fraction: f64) -> StepTuning {
    let speed = fraction.sqrt();
    StepTuning {
        cartesian_speed: tuning.cartesian_speed * speed,
        cartesian_acceleration: tuning.cartesian_acceleration * fraction,
        angular_speed: tuning.angular_speed * speed,
        angular_acceleration: tuning.angular_acceleration * fraction,
        joint_limit_fraction: tuning.joint_limit_fraction * fraction,
        ..*tuning
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stance::Stance;
    use inchworm_kinematics::{ArmModel, World};

    fn plan(payload_kg: f64) -> (ArmModel, Result<StepPlan, PlanError>) {
        let mut model = ArmModel::preset("default").unwrap();
        model.payload_kg = payload_kg;
        let world = World::preset("default").unwrap();
        let step = crate::testing::planner(&model, &world).plan_step(
            Stance::initial(&world),
            JointVector::from(world.home),
            1,
        );
        (model, step)
    }

    fn load_of(model: &ArmModel, step: &StepPlan) -> PayloadLoad {
        let chain = Chain::new(model, step.before.support);
        step_load(&chain, &model.limits, model.payload_kg, step, 1e-3)
    }

    #[test]
    fn no_payload_is_planned_at_full_speed() {
        let (model, step) = plan(0.0);
        let step = step.unwrap();
        assert_eq!(step.timing_fraction, 1.0);
        assert_eq!(load_of(&model, &step), PayloadLoad::NONE);
    }

    #[test]
    fn a_payload_slows_the_step_along_the_same_path_within_the_margin() {
        let (_, light) = plan(0.0);
        let light = light.unwrap();
        for kg in [500.0, 1000.0] {
            let (model, heavy) = plan(kg);
            let heavy = heavy.unwrap();
            let mut at_full = model.clone();
            at_full.payload_kg = kg;
            let full_load = load_of(&at_full, &light);
            assert!(
                full_load.latch.fraction_of(&LATCH_RATING) > LATCH_LOAD_MARGIN,
                "precondition: {kg} kg at full speed loads the latch beyond the margin: {full_load:?}"
            );
            assert!(heavy.timing_fraction < 1.0, "{kg} kg: slowed");
            let load = load_of(&model, &heavy);
            assert!(
                load.latch.fraction_of(&LATCH_RATING) <= LATCH_LOAD_MARGIN,
                "{kg} kg: {load:?} within {LATCH_LOAD_MARGIN} of {LATCH_RATING:?}"
            );
            assert!(
                load.motor_torque_nm <= MOTOR_LOAD_MARGIN * MOTOR_TORQUE_RATING_NM,
                "{kg} kg: {load:?} within {MOTOR_LOAD_MARGIN} of {MOTOR_TORQUE_RATING_NM} N m"
            );
            assert!(heavy.motion_duration() > light.motion_duration());
            assert!(
                (heavy.pre_approach_q - light.pre_approach_q).amax() < 1e-9,
                "same path"
            );
            assert!(
                (heavy.latch_q - light.latch_q).amax() < 1e-6,
                "same latch pose"
            );
        }
    }

    /// The payload whose latch load at full speed is within the latch's margin but
    /// whose joint torques are not: the motors' term alone slows its step.
    #[test]
    fn a_payload_the_latch_carries_but_the_motors_cannot_follow_is_slowed_for_the_motors() {
        let (_, light) = plan(0.0);
        let light = light.unwrap();
        let unit = {
            let mut model = ArmModel::preset("default").unwrap();
            model.payload_kg = 1.0;
            load_of(&model, &light)
        };
        // Loads scale with the mass: find one the latch takes and the motors do not.
        let latch_kg = LATCH_LOAD_MARGIN / unit.latch.fraction_of(&LATCH_RATING);
        let motor_kg = MOTOR_LOAD_MARGIN * MOTOR_TORQUE_RATING_NM / unit.motor_torque_nm;
        assert!(
            motor_kg < latch_kg,
            "on the default step the motors bind first: {motor_kg:.1} kg against the latch's {latch_kg:.1} kg ({unit:?})"
        );
        let kg = 0.5 * (motor_kg + latch_kg);
        let (model, heavy) = plan(kg);
        let heavy = heavy.unwrap();
        assert!(heavy.timing_fraction < 1.0, "{kg:.1} kg: slowed");
        let load = load_of(&model, &heavy);
        assert!(
            load.motor_torque_nm <= MOTOR_LOAD_MARGIN * MOTOR_TORQUE_RATING_NM,
            "{kg:.1} kg: {load:?}"
        );
        // And the motors' term is what slowed it: the latch alone would have let it go.
        assert!(timing_fraction(
            PayloadLoad {
                motor_torque_nm: 0.0,
                ..load_of(
                    &{
                        let mut m = model.clone();
                        m.payload_kg = kg;
                        m
                    },
                    &light
                )
            },
            kg
        )
        .is_ok_and(|f| f == 1.0));
    }

    #[test]
    fn a_payload_no_slowing_can_carry_is_refused_naming_the_load() {
        let (_, step) = plan(1e6);
        let Err(PlanError::PayloadTooHeavy(e)) = step else {
            panic!("{step:?}")
        };
        assert_eq!(e.payload_kg, 1e6);
        let text = e.to_string();
        assert!(
            text.contains("1000000 kg") && text.contains(" N m"),
            "{text}"
        );
    }
}
