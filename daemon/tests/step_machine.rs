//! The step state machine driven tick by tick against the kinematic backend
//! (no processes, no clocks): property tests over stops at random ticks and
//! targets the magnet cannot capture, checking the invariants on every tick.
use inchworm_backend::{MeasuredState, SimulatorQueries};
use inchworm_daemon::r#loop::abort::Abort;
use inchworm_daemon::r#loop::step_machine::{GoalEnd, StepMachine};
use inchworm_hosting::active_driver;
use inchworm_kinematics::{jacobian, ArmEnd, ArmModel, Chain, JointState, JointVector, World};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{Planner, WalkPlan};
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::{AbortCause, HoldTestResult, OutcomeCode, PhaseCode};
use inchworm_sim::KinematicBackend;
use proptest::prelude::*;

mod common;
use common::walker::{apply_setpoint, tick_ns, view, DT};

struct Run {
    ends: Vec<GoalEnd>,
    final_latched: [bool; 2],
    final_stance: Stance,
    ticks: u64,
}

/// The goal ended once, and succeeded.
fn assert_one_success(ends: &[GoalEnd]) {
    assert_eq!(ends.len(), 1);
    assert_eq!(
        ends[0].outcome,
        OutcomeCode::Succeeded,
        "{:?}",
        ends[0].abort
    );
}

/// Runs a walk to `targets` with the backend seeing `sim_world`; stops at `stop_at` if given.
fn run_walk(targets: &[usize], sim_world: &World, stop_at: Option<u64>) -> Run {
    run_walk_stopping(targets, sim_world, stop_at, None)
}

/// As [`run_walk`], also stopping at the first tick in `stop_in` if given.
fn run_walk_stopping(
    targets: &[usize],
    sim_world: &World,
    stop_at: Option<u64>,
    mut stop_in: Option<PhaseCode>,
) -> Run {
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    let tuning = StepTuning::default();
    let stance = Stance::initial(&world);
    let q0 = JointVector::from_column_slice(&world.home);
    let planner = Planner {
        model: &model,
        world: &world,
        tuning: &tuning,
        dt: DT,
    };
    let plan = planner
        .plan_walk(stance, q0, targets)
        .expect("the default walk plans");

    let mut backend = active_driver(KinematicBackend::new(), &model, sim_world, 0)
        .expect("configure and activate");
    let mut machine = StepMachine::new(&model, &world, tuning, DT, stance, q0);
    machine
        .start(7, plan)
        .expect("the machine starts at the plan's start");

    let mut ends = Vec::new();
    let mut measured = backend.read();
    let mut previous = machine.setpoint().q;
    let mut tick = 0u64;
    while tick < 200_000 {
        tick += 1;
        if Some(tick) == stop_at || stop_in.take_if(|p| *p == machine.phase_code()).is_some() {
            machine.request_stop();
        }
        let out = machine.tick(&view(&measured));
        assert!(
            !out.guard_tripped,
            "tick {tick}: the machine tried to release the last hold"
        );
        let s = *machine.setpoint();
        for j in 0..7 {
            let step = (s.q[j] - previous[j]).abs();
            assert!(
                step <= model.limits[j].max_velocity * DT * (1.0 + 1e-6) + 1e-12,
                "tick {tick}: joint {} stepped {step}",
                j + 1
            );
            assert!(s.q[j].is_finite() && s.qd[j].is_finite() && s.qdd[j].is_finite());
        }
        previous = s.q;
        let now = tick_ns(tick);
        measured = apply_setpoint(&mut backend, &machine, tick, now);
        let latched = view(&measured).latched;
        assert!(latched[0] || latched[1], "tick {tick}: both ends unlatched");
        assert!(
            !backend.backend().free_floating(),
            "tick {tick}: the arm floats"
        );
        if let Some(end) = out.finished {
            ends.push(end);
        }
        if !machine.is_busy() && machine.phase_code() == PhaseCode::Idle {
            break;
        }
    }
    let v = view(&measured);
    Run {
        ends,
        final_latched: v.latched,
        final_stance: machine.stance(),
        ticks: tick,
    }
}

#[test]
fn a_two_step_walk_succeeds_and_ends_in_double_support_on_the_third_base() {
    let world = World::preset("default").unwrap();
    let run = run_walk(&[1, 2], &world, None);
    assert_one_success(&run.ends);
    assert_eq!(run.ends[0].goal_id, 7);
    assert_eq!(run.final_latched, [true, true]);
    assert_eq!(run.final_stance.support_base, 2);
    assert_eq!(run.final_stance.swing_base, Some(1));
    assert!(run.ticks > 1000);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn a_stop_at_any_tick_ends_the_goal_once_with_a_latched_end(stop_at in 1u64..14_000) {
        let world = World::preset("default").unwrap();
        let run = run_walk(&[1, 2], &world, Some(stop_at));
        prop_assert_eq!(run.ends.len(), 1, "exactly one outcome");
        let end = run.ends[0];
        prop_assert!(end.outcome == OutcomeCode::Succeeded || (end.outcome == OutcomeCode::Aborted && end.abort.cause == AbortCause::StoppedByRequest), "{:?}", end);
        prop_assert!(run.final_latched[0] || run.final_latched[1]);
    }

    #[test]
    fn a_target_the_magnet_cannot_capture_aborts_after_retries_with_the_support_latched(shift in 1.2f64..4.0) {
        let world = World::preset("default").unwrap();
        let mut sim_world = world.clone();
        let tol = world.envelope.position_tolerance;
        let b = &mut sim_world.bases[1];
        let sideways = b.axis.cross(&nalgebra::Vector3::new(0.3, 0.5, 0.8)).normalize();
        b.position += sideways * (shift * tol);
        let run = run_walk(&[1, 2], &sim_world, None);
        prop_assert_eq!(run.ends.len(), 1);
        prop_assert_eq!(run.ends[0].outcome, OutcomeCode::Aborted);
        prop_assert_eq!(run.ends[0].abort.cause, AbortCause::LatchNotConfirmed, "{:?}", run.ends[0].abort);
        prop_assert!(run.ends[0].abort.reason.as_str().contains("after 3 attempts"), "{:?}", run.ends[0].abort);
        prop_assert_eq!(run.final_latched, [true, false]);
        prop_assert_eq!(run.final_stance.support_base, 0);
    }
}

/// A stop in double support: both ends are latched, the step is made. On the
/// last step the support swaps and the goal succeeds; before it, the goal ends
/// aborted after the step (the README says the same).
#[test]
fn a_stop_in_double_support_completes_that_step() {
    let world = World::preset("default").unwrap();
    let last = run_walk_stopping(&[1], &world, None, Some(PhaseCode::DoubleSupport));
    assert_one_success(&last.ends);
    assert_eq!(last.final_latched, [true, true]);

    let first_of_two = run_walk_stopping(&[1, 2], &world, None, Some(PhaseCode::DoubleSupport));
    assert_eq!(first_of_two.ends.len(), 1);
    assert_eq!(first_of_two.ends[0].outcome, OutcomeCode::Aborted);
    assert_eq!(
        first_of_two.ends[0].abort.cause,
        AbortCause::StoppedByRequest
    );
    assert_eq!(
        first_of_two.ends[0].abort.reason.as_str(),
        "stopped by request after step 1 of 2"
    );
}

/// The default station, its start and the plan of its first step for `model`.
fn first_step(model: &ArmModel) -> (World, StepTuning, Stance, JointVector, WalkPlan) {
    let world = World::preset("default").unwrap();
    let tuning = StepTuning::default();
    let stance = Stance::initial(&world);
    let q0 = JointVector::from_column_slice(&world.home);
    let planner = Planner {
        model,
        world: &world,
        tuning: &tuning,
        dt: DT,
    };
    let plan = planner.plan_walk(stance, q0, &[1]).expect("the step plans");
    (world, tuning, stance, q0, plan)
}

/// What a late-feedback run shows of one tick, after the machine ticked.
struct LateTick<'a> {
    tick: u64,
    /// Ticks since the stall began, while it lasts.
    stalled_for: Option<u64>,
    /// The stall began on this tick.
    stall_began: bool,
    previous: &'a JointState,
    setpoint: &'a JointState,
    measured: &'a MeasuredState,
    hold_acceleration: [f64; 7],
}

/// How a late-feedback run went.
struct LateRun {
    stall_from: Option<u64>,
    ends: Vec<GoalEnd>,
}

/// One step of `model` on the default station, driven against the kinematic backend
/// for at most `max_ticks`: from the first tick `stall_when(ticks in transfer, previous
/// setpoint)` holds, the backend stalls for `stall_ticks` (nothing is applied, its
/// feedback ages a millisecond a tick); `each` sees every tick once the machine ticked.
/// Ends when the machine is idle again.
fn run_with_late_feedback(
    model: &ArmModel,
    max_ticks: u64,
    stall_ticks: u64,
    stall_when: impl Fn(u64, &JointState) -> bool,
    mut each: impl FnMut(&LateTick),
) -> LateRun {
    let (world, tuning, stance, q0, plan) = first_step(model);
    let mut backend =
        active_driver(KinematicBackend::new(), model, &world, 0).expect("configure and activate");
    let mut machine = StepMachine::new(model, &world, tuning, DT, stance, q0);
    machine.start(7, plan).unwrap();
    let mut stall_from = None;
    let mut measured = backend.read();
    let mut ends = Vec::new();
    let mut in_transfer = 0u64;
    let mut tick = 0u64;
    let mut previous = *machine.setpoint();
    while tick < max_ticks {
        tick += 1;
        if machine.phase_code() == PhaseCode::Transfer {
            in_transfer += 1;
        }
        let stall_began = stall_from.is_none() && stall_when(in_transfer, &previous);
        if stall_began {
            stall_from = Some(tick);
        }
        let stalled_for = stall_from
            .map(|from| tick - from)
            .filter(|&n| n < stall_ticks);
        let age_ns = stalled_for.map_or(0, |n| (n + 1) * 1_000_000);
        let out = machine.tick_aged(&view(&measured), age_ns);
        let s = *machine.setpoint();
        each(&LateTick {
            tick,
            stalled_for,
            stall_began,
            previous: &previous,
            setpoint: &s,
            measured: &measured,
            hold_acceleration: machine.hold_acceleration(),
        });
        if stalled_for.is_none() {
            measured = apply_setpoint(&mut backend, &machine, tick, tick_ns(tick));
        }
        previous = s;
        if let Some(end) = out.finished {
            ends.push(end);
        }
        if !machine.is_busy() && machine.phase_code() == PhaseCode::Idle {
            break;
        }
    }
    LateRun { stall_from, ends }
}

/// The backend stalls mid-transfer for `stall_ticks` (nothing is applied, its feedback
/// ages): the machine's setpoint runs on for at most the late bound, then holds at rest
/// where it is; once feedback is fresh the clock ramps up again and the step succeeds.
#[test]
fn late_feedback_holds_the_setpoint_and_the_step_resumes() {
    let model = ArmModel::preset("default").unwrap();
    let late_bound_ticks = (StepTuning::default().feedback_late_s / DT).round() as u64;
    let mut held_at = None;
    let run = run_with_late_feedback(
        &model,
        200_000,
        800,
        |in_transfer, _| in_transfer == 300,
        |t| {
            let Some(n) = t.stalled_for else { return };
            let s = t.setpoint;
            let ahead = (s.q - t.measured.q).amax();
            assert!(
                ahead <= (late_bound_ticks + 1) as f64 * DT + 1e-9,
                "tick {}: the setpoint ran {ahead} rad ahead of the stalled arm",
                t.tick
            );
            if n > late_bound_ticks {
                let held = *held_at.get_or_insert(s.q);
                assert_eq!(
                    s.q, held,
                    "tick {}: the setpoint holds while feedback is late",
                    t.tick
                );
                assert_eq!(s.qd, JointVector::zeros(), "tick {}: at rest", t.tick);
            }
        },
    );
    assert!(
        run.stall_from.is_some() && held_at.is_some(),
        "the stall happened"
    );
    assert_one_success(&run.ends);
}

/// A step slowed for a heavy payload, its feedback late mid-transfer: the setpoint is
/// not stopped at once (that would brake the payload harder than the latch-load rule
/// allows) but slows to rest over the stop ramp, its acceleration within the step's
/// hold share on top of the slowed plan's own; the step then resumes and succeeds.
#[test]
fn late_feedback_on_a_heavy_step_slows_within_the_hold_share() {
    let mut model = ArmModel::preset("default").unwrap();
    model.payload_kg = 200.0;
    let (_, tuning, _, _, plan) = first_step(&model);
    let slowed = plan.step(0).expect("one step").timing_fraction;
    assert!(
        slowed < 1.0,
        "precondition: 200 kg slows the step ({slowed})"
    );
    let late_bound_ticks = (tuning.feedback_late_s / DT).round() as u64;
    let mut came_to_rest = false;
    let mut fastest_at_stall = 0.0f64;
    let mut speeds_at_stall = JointVector::zeros();
    let run = run_with_late_feedback(
        &model,
        400_000,
        6000,
        |in_transfer, previous| in_transfer > 0 && previous.qd.amax() > 0.05,
        |t| {
            let (tick, s, previous) = (t.tick, t.setpoint, t.previous);
            if t.stall_began {
                fastest_at_stall = previous.qd.amax();
                speeds_at_stall = previous.qd;
            }
            let allowed = t.hold_acceleration;
            for (j, share) in allowed.iter().enumerate() {
                let acceleration = (s.qd[j] - previous.qd[j]).abs() / DT;
                assert!(
                    acceleration <= 2.0 * share + 1e-6,
                    "tick {tick}: joint {} changes speed at {acceleration} rad/s^2, beyond \
                     twice the hold share {share}",
                    j + 1,
                );
            }
            let Some(n) = t.stalled_for else { return };
            // Ahead of the stalled arm by no more than the late bound's travel plus the
            // fastest speed since the stall for the time the hold share takes to bring the
            // most constrained joint to rest from it (not half that: the plan's own
            // acceleration under the slowing clock is of the same share, so the speed need
            // not fall linearly). Without the slowing it would run on for the whole stall.
            for j in 0..7 {
                speeds_at_stall[j] = speeds_at_stall[j].abs().max(s.qd[j].abs());
            }
            let time_to_rest = (0..7)
                .map(|j| speeds_at_stall[j] / allowed[j])
                .fold(0.0, f64::max);
            for j in 0..7 {
                let v = speeds_at_stall[j];
                let bound = (late_bound_ticks + 1) as f64 * DT * v + v * time_to_rest;
                let ahead = (s.q[j] - t.measured.q[j]).abs();
                assert!(
                    ahead <= bound + 1e-3,
                    "tick {tick}: joint {} ran {ahead} rad ahead of the stalled arm (bound \
                     {bound})",
                    j + 1
                );
            }
            if n > late_bound_ticks && s.qd == JointVector::zeros() {
                came_to_rest = true;
            }
        },
    );
    assert!(
        run.stall_from.is_some(),
        "the stall happened while the arm moved"
    );
    assert!(
        fastest_at_stall > 0.05,
        "the arm was moving when feedback stopped"
    );
    assert!(
        came_to_rest,
        "the setpoint came to rest while feedback was late"
    );
    assert_one_success(&run.ends);
}

/// A fault hold mid-transfer (the arm lagging its setpoint): the setpoint starts from the
/// measured joints and speeds, decelerates within the hold's acceleration (the latch-load
/// rule's share of the limits), and the goal ends once, when the arm is at rest.
#[test]
fn a_fault_hold_decelerates_from_the_measured_arm_within_the_hold_acceleration() {
    let model = ArmModel::preset("default").unwrap();
    let (world, tuning, stance, q0, plan) = first_step(&model);
    let mut machine = StepMachine::new(&model, &world, tuning, DT, stance, q0);
    machine.start(7, plan).unwrap();
    let mut fb = inchworm_daemon::r#loop::step_machine::FeedbackView::at_rest([true, true], q0);
    // Into the transfer, then well into it (the arm moving).
    let mut ticks = 0;
    let mut in_transfer = 0;
    while in_transfer < 300 {
        in_transfer += (machine.phase_code() == PhaseCode::Transfer) as u32;
        if machine.phase_code() == PhaseCode::Retreat {
            fb.latched = [true, false];
        }
        machine.tick(&fb);
        fb.q = machine.setpoint().q;
        ticks += 1;
        assert!(ticks < 100_000);
    }
    let ahead = *machine.setpoint();
    assert!(ahead.qd.amax() > 0.1, "precondition: moving");
    // The arm lags: 0.1 rad behind on every joint, at half the setpoint's speed.
    let measured_q = ahead.q - ahead.qd.map(|v| 0.1 * v.signum());
    let measured_qd = ahead.qd * 0.5;
    let abort = Abort::tracking_error("test");
    let at_once = machine.hold_at(stance, measured_q, measured_qd, abort);
    assert!(at_once.is_none(), "the goal ends once the arm is at rest");
    let limit = machine.hold_acceleration();
    let mut previous = *machine.setpoint();
    assert_eq!(previous.q, measured_q, "from where the arm is");
    let mut ends = Vec::new();
    for _ in 0..20_000 {
        let out = machine.tick(&fb);
        let s = *machine.setpoint();
        assert!(
            (s.q - measured_q).amax() < 0.5,
            "stays near the measured arm"
        );
        for (j, bound) in limit.iter().enumerate() {
            let a = (s.qd[j] - previous.qd[j]).abs() / DT;
            assert!(a <= bound * 1.01 + 1e-6, "joint {j}: {a} rad/s² > {bound}");
        }
        previous = s;
        ends.extend(out.finished);
        if !machine.is_busy() {
            break;
        }
    }
    assert_eq!(ends.len(), 1);
    assert_eq!(ends[0].outcome, OutcomeCode::Aborted);
    assert_eq!(
        ends[0].abort, abort,
        "the goal ends with the hold's cause and words"
    );
    assert_eq!(ends[0].abort.cause, AbortCause::TrackingError);
    assert_eq!(machine.setpoint().qd, JointVector::zeros(), "at rest");
}

/// What one step did in its hold test, driven against the kinematic backend with
/// `tamper` changing the feedback view on the `n`th tick of double support.
struct HoldRun {
    end: GoalEnd,
    /// The joints at the latch, and the largest end displacement of the setpoint from
    /// there during double support (m, forward kinematics from the support).
    q_latch: JointVector,
    largest_pull_m: f64,
    double_support_ticks: u64,
    last_setpoint: JointVector,
    magnets_at_end: [bool; 2],
    stance_at_end: Stance,
    health: [inchworm_protocol::LatchHealth; 2],
}

fn hold_run(
    tamper: impl Fn(u64, &mut inchworm_daemon::r#loop::step_machine::FeedbackView),
) -> HoldRun {
    let model = ArmModel::preset("default").unwrap();
    let (world, tuning, stance, q0, plan) = first_step(&model);
    let support = Chain::new(&model, ArmEnd::End0);
    let mut backend =
        active_driver(KinematicBackend::new(), &model, &world, 0).expect("configure and activate");
    let mut machine = StepMachine::new(&model, &world, tuning, DT, stance, q0);
    machine.start(7, plan).unwrap();
    let mut measured = backend.read();
    let mut q_latch = None;
    let mut largest_pull_m = 0.0f64;
    let mut double_support_ticks = 0u64;
    for tick in 1..200_000u64 {
        let mut fb = view(&measured);
        let before = machine.setpoint().q;
        if machine.phase_code() == PhaseCode::DoubleSupport {
            double_support_ticks += 1;
            let q_latch = *q_latch.get_or_insert(before);
            tamper(double_support_ticks, &mut fb);
            let moved =
                support.fk(&before).translation.vector - support.fk(&q_latch).translation.vector;
            largest_pull_m = largest_pull_m.max(moved.norm());
        }
        let out = machine.tick(&fb);
        let s = *machine.setpoint();
        let now = tick * 1_000_000;
        measured = apply_setpoint(&mut backend, &machine, tick, now);
        if let Some(end) = out.finished {
            return HoldRun {
                end,
                q_latch: q_latch.expect("the step reached double support"),
                largest_pull_m,
                double_support_ticks,
                last_setpoint: s.q,
                magnets_at_end: machine.magnet_on(),
                stance_at_end: machine.stance(),
                health: machine.latch_health(),
            };
        }
    }
    panic!("the step never ended");
}

/// A new latch is pulled on before the support swap: the setpoint moves the new end
/// back along its base axis by the tuning's pull (4 mm) and returns to the joints it
/// latched at; the step then succeeds.
#[test]
fn a_new_latch_is_pulled_on_before_the_support_swap() {
    let tuning = StepTuning::default();
    let run = hold_run(|_, _| {});
    assert_eq!(run.end.outcome, OutcomeCode::Succeeded, "{:?}", run.end);
    println!(
        "hold test: the setpoint pulled the new end {:.2} mm over {} ticks of double support",
        run.largest_pull_m * 1e3,
        run.double_support_ticks
    );
    assert!(
        (run.largest_pull_m - tuning.hold_test_pull_m).abs() < 0.1 * tuning.hold_test_pull_m,
        "pulled {} m, the tuning says {} m",
        run.largest_pull_m,
        tuning.hold_test_pull_m
    );
    let test_ticks =
        ((2.0 * tuning.hold_test_ramp_s + tuning.hold_test_hold_s) / DT).floor() as u64;
    assert!(run.double_support_ticks >= test_ticks);
    assert!((run.last_setpoint - run.q_latch).amax() < 1e-9);
    let health = run.health[1];
    assert_eq!(health.latches, 1);
    assert_eq!(health.base, 1);
    assert_eq!(health.hold_result(), Ok(HoldTestResult::Passed));
    assert!((health.hold_pull_m - tuning.hold_test_pull_m).abs() < 1e-9);
    assert!(health.time_to_latch_s > 0.0);
    assert_eq!(run.health[0].latches, 0, "end 0 made no latch");
}

/// The new latch lets go during its hold test: the goal ends `hold-test-failed`, the new
/// end's magnet goes off, the old support keeps its magnet and stays the support.
#[test]
fn a_latch_that_lets_go_under_the_pull_aborts_and_the_support_stays() {
    let run = hold_run(|n, fb| {
        if n >= 150 {
            fb.latched[1] = false;
        }
    });
    assert_eq!(run.end.outcome, OutcomeCode::Aborted);
    assert_eq!(run.end.abort.cause, AbortCause::HoldTestFailed);
    assert!(
        run.end
            .abort
            .reason
            .as_str()
            .starts_with("hold test failed on base"),
        "{}",
        run.end.abort.reason
    );
    assert_eq!(run.magnets_at_end, [true, false]);
    assert_eq!(run.health[1].hold_result(), Ok(HoldTestResult::Failed));
    assert_eq!(run.stance_at_end.support, ArmEnd::End0);
    assert!(run.largest_pull_m > 0.0, "the pull had begun");
}

/// Efforts that say the latch already carries more than half its rating stop the pull
/// from growing: the setpoint stays within a hair of the latch joints.
#[test]
fn the_pull_grows_no_further_once_the_efforts_reach_the_rating_share() {
    let model = ArmModel::preset("default").unwrap();
    let support = Chain::new(&model, ArmEnd::End0);
    let rating = inchworm_planner::latch_load::LATCH_RATING.force_n;
    let run = hold_run(|_, fb| {
        let j = jacobian(&support, &fb.q);
        let wrench = nalgebra::Vector6::new(0.0, 0.0, 0.6 * rating, 0.0, 0.0, 0.0);
        fb.effort = j.transpose() * wrench;
    });
    assert_eq!(run.end.outcome, OutcomeCode::Succeeded, "{:?}", run.end);
    let tuning = StepTuning::default();
    assert!(
        run.largest_pull_m < 0.01 * tuning.hold_test_pull_m,
        "pulled {} m against a loaded latch",
        run.largest_pull_m
    );
}
