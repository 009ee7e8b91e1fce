//! `armctl plan` and `armctl route`: dry runs of the daemon's own planner
//! from where the arm stands. armctl loads the arm and world the daemon was
//! started with (`--arm`, `--world`), checks them against the fingerprints in
//! the daemon's status, takes the stance and joints from that status, and
//! calls the very `Planner` armd runs for a goal. Nothing is sent.
use crate::daemon_link::{DaemonLink, LinkError};
use clap::Args;
use inchworm_kinematics::{
    arm_fingerprint, world_fingerprint, ArmEnd, ArmModel, Clearance, JointVector, ModelError,
    World, WorldError,
};
use inchworm_planner::route::{Route, RouteError};
use inchworm_planner::stance::Stance;
use inchworm_planner::step_plan::{PlanError, Planner, StepPlan};
use inchworm_planner::tuning::StepTuning;
use inchworm_protocol::{PhaseCode, Status};
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use thiserror::Error;

/// The arm and world armd plans with, as armd was given them.
#[derive(Debug, Args)]
pub struct Setup {
    /// The arm armd was started with: a preset (default, seed) or a TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "default")]
    pub arm: String,
    /// The world armd was started with: a preset (default, module) or a TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "default")]
    pub world: String,
}

#[derive(Debug, Args)]
pub struct SetupArgs {
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    #[command(flatten)]
    pub setup: Setup,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Error)]
pub enum PlanCommandError {
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("--arm: {0}")]
    Arm(#[from] ModelError),
    #[error("--world: {0}")]
    World(#[from] WorldError),
    #[error("the daemon on instance `{instance}` does not state its arm and world (an armd older than `armctl plan`)")]
    NotStated { instance: String },
    #[error("the daemon on instance `{instance}` runs another {part} than --{part} {value}: give armctl the --{part} armd was started with")]
    Mismatch {
        instance: String,
        part: &'static str,
        value: String,
    },
    #[error("the daemon on instance `{instance}` is {phase}: a plan starts from an arm at rest; wait until `armctl status` shows idle")]
    NotAtRest {
        instance: String,
        phase: std::borrow::Cow<'static, str>,
    },
    #[error("the daemon's status on instance `{instance}` names no support base (end {end} on base index {base})")]
    NoStance {
        instance: String,
        end: usize,
        base: i32,
    },
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Goal(#[from] inchworm_protocol::GoalRequestError),
}

/// Refuses a name the wire cannot carry (too long) before it is looked up, so that
/// it is called too long rather than unknown; the limit is the goal command's own.
fn wire_name(base: &str) -> Result<(), PlanCommandError> {
    inchworm_protocol::Command::step(base)?;
    Ok(())
}

/// The daemon's setup, checked, and where its arm stands.
pub struct Standing {
    pub model: ArmModel,
    pub world: World,
    pub tuning: StepTuning,
    pub stance: Stance,
    pub q: JointVector,
    pub dt: f64,
}

impl Standing {
    pub fn planner(&self) -> Planner<'_> {
        Planner {
            model: &self.model,
            world: &self.world,
            tuning: &self.tuning,
            dt: self.dt,
        }
    }
}

/// Loads `--arm` and `--world`, reads the daemon's status and refuses a
/// daemon that plans with another arm or world, or whose arm is moving.
pub fn standing(instance: &str, args: &Setup) -> Result<Standing, PlanCommandError> {
    let model = ArmModel::load(&args.arm)?;
    let world = World::load(&args.world)?;
    let mut link = DaemonLink::open(instance)?;
    let instance = instance.to_string();
    if !link.daemon_present()? {
        return Err(LinkError::NoDaemon { instance }.into());
    }
    let status = link.status(Duration::from_secs(2))?;
    if status.arm_fingerprint == 0 || status.world_fingerprint == 0 {
        return Err(PlanCommandError::NotStated { instance });
    }
    if status.arm_fingerprint != arm_fingerprint(&model) {
        return Err(PlanCommandError::Mismatch {
            instance,
            part: "arm",
            value: args.arm.clone(),
        });
    }
    if status.world_fingerprint != world_fingerprint(&world) {
        return Err(PlanCommandError::Mismatch {
            instance,
            part: "world",
            value: args.world.clone(),
        });
    }
    if status.goal_active != 0 || status.phase() != Ok(PhaseCode::Idle) {
        return Err(PlanCommandError::NotAtRest {
            instance,
            phase: PhaseCode::describe(status.phase),
        });
    }
    let stance = stance_of(&status, &world).map_err(|(end, base)| PlanCommandError::NoStance {
        instance: instance.clone(),
        end,
        base,
    })?;
    Ok(Standing {
        model,
        world,
        tuning: StepTuning::default(),
        stance,
        q: JointVector::from_column_slice(&status.q),
        dt: 1.0 / status.rate_hz,
    })
}

/// The stance a status reports; on failure the support end and its base index.
fn stance_of(s: &Status, world: &World) -> Result<Stance, (usize, i32)> {
    let support = if s.support_end == 0 {
        ArmEnd::End0
    } else {
        ArmEnd::End1
    };
    let base = |end: ArmEnd| {
        usize::try_from(s.latched_base[end.index()])
            .ok()
            .filter(|&i| i < world.bases.len())
    };
    let support_base = base(support).ok_or((support.index(), s.latched_base[support.index()]))?;
    Ok(Stance {
        support,
        support_base,
        support_roll: s.support_roll,
        swing_base: base(support.other()),
    })
}

/// `armctl plan BASE`.
pub fn plan(args: &SetupArgs, base: &str) -> Result<i32, PlanCommandError> {
    wire_name(base)?;
    let st = standing(&args.instance, &args.setup)?;
    let planner = st.planner();
    let target = planner.resolve(base)?;
    let start = Instant::now();
    let result = planner.plan_step(st.stance, st.q, target);
    let plan_ms = start.elapsed().as_secs_f64() * 1e3;
    let from = &st.world.bases[st.stance.support_base].name;
    match result {
        Ok(step) => {
            if args.json {
                let mut v = step_json(&planner, &step);
                v["accepted"] = json!(true);
                v["plan_ms"] = json!(plan_ms);
                println!("{v}");
            } else {
                println!(
                    "step onto `{base}` from `{from}` (end {} swings): {:.2} s of motion; planned in {plan_ms:.0} ms",
                    st.stance.swing().index(),
                    step.motion_duration()
                );
                for line in phase_lines(&planner, &step) {
                    println!("  {line}");
                }
                let least = step.clearance.least();
                println!(
                    "  nearest: {:.4} m, {} (margin {:.3} m)",
                    least.distance,
                    what_is_near(&planner, &least),
                    st.tuning.clearance_margin
                );
            }
            Ok(0)
        }
        Err(e) => {
            if args.json {
                println!(
                    "{}",
                    json!({"accepted": false, "base": base, "from": from, "reason": e.to_string(), "plan_ms": plan_ms})
                );
            } else {
                println!("step onto `{base}` from `{from}` cannot be done: {e}");
            }
            Ok(1)
        }
    }
}

/// `armctl route BASE`.
pub fn route(args: &SetupArgs, base: &str) -> Result<i32, PlanCommandError> {
    wire_name(base)?;
    let st = standing(&args.instance, &args.setup)?;
    let planner = st.planner();
    let target = planner.resolve(base)?;
    let from = st.world.bases[st.stance.support_base].name.clone();
    match planner.route(st.stance, st.q, target) {
        Ok(r) => {
            print_route(args.json, &planner, &from, base, &r);
            Ok(0)
        }
        Err(e) => {
            if args.json {
                println!(
                    "{}",
                    json!({"found": false, "base": base, "from": from, "reason": e.to_string()})
                );
            } else {
                println!("{e}");
            }
            Ok(1)
        }
    }
}

/// The route for `armctl walk --to`, or why there is none.
pub fn route_for_walk(
    instance: &str,
    args: &Setup,
    base: &str,
) -> Result<(Result<Route, RouteError>, Vec<String>), PlanCommandError> {
    wire_name(base)?;
    let st = standing(instance, args)?;
    let planner = st.planner();
    let target = planner.resolve(base)?;
    let names = st.world.bases.iter().map(|b| b.name.clone()).collect();
    Ok((planner.route(st.stance, st.q, target), names))
}

fn print_route(json_out: bool, planner: &Planner, from: &str, to: &str, r: &Route) {
    let motion: f64 = r.steps.iter().map(StepPlan::motion_duration).sum();
    if json_out {
        println!(
            "{}",
            json!({
                "found": true,
                "from": from,
                "base": to,
                "shortest": "steps",
                "steps": r.steps.iter().map(|s| step_json(planner, s)).collect::<Vec<_>>(),
                "motion_s": motion,
                "step_plans": r.step_plans,
                "search_s": r.search_s,
            })
        );
        return;
    }
    if r.steps.is_empty() {
        println!("route to `{to}`: an end already holds it (0 steps, 0 full step plans)");
        return;
    }
    println!(
        "route from `{from}` to `{to}`: {} step(s), the fewest; {motion:.1} s of motion",
        r.steps.len(),
    );
    println!(
        "  searched in {:.3} s with {} full step plan(s)",
        r.search_s, r.step_plans
    );
    for (i, s) in r.steps.iter().enumerate() {
        let least = s.clearance.least();
        println!(
            "  {}. end {} {} -> {}  {:5.2} s  nearest {:.3} m ({})",
            i + 1,
            s.before.swing().index(),
            s.before
                .swing_base
                .map_or("(free)", |b| planner.world.bases[b].name.as_str()),
            planner.world.bases[s.target_base].name,
            s.motion_duration(),
            least.distance,
            what_is_near(planner, &least)
        );
    }
}

pub(crate) fn what_is_near(planner: &Planner, c: &Clearance) -> String {
    format!("link {} to {}", c.link, planner.obstacle_name(c.obstacle))
}

/// The step's phases as lines for a person.
fn phase_lines(planner: &Planner, step: &StepPlan) -> Vec<String> {
    let t = planner.tuning;
    let near =
        |c: &Clearance| format!("nearest {:.4} m ({})", c.distance, what_is_near(planner, c));
    let mut lines = Vec::new();
    if let (Some(r), Some(c)) = (step.retreat, step.clearance.retreat) {
        lines.push(format!(
            "release   magnet off, wait for the unlatch (at most {:.1} s)",
            t.release_timeout_s
        ));
        lines.push(format!("retreat   {:6.2} s  {}", r.duration(), near(&c)));
    }
    let segments = step.transfer.segment_count();
    lines.push(format!(
        "transfer  {:6.2} s  {}  {}",
        step.transfer.duration(),
        near(&step.clearance.transfer),
        if segments == 1 {
            "direct".to_string()
        } else {
            format!("through {} waypoint(s)", segments - 1)
        }
    ));
    lines.push(format!(
        "approach  {:6.2} s  {}",
        step.approach.duration(),
        near(&step.clearance.approach)
    ));
    lines.push(format!(
        "latch     magnet on, wait for the latch (at most {:.1} s, {} attempts), then {:.1} s in double support",
        t.latch_timeout_s, t.latch_attempts, t.double_support_dwell_s
    ));
    lines
}

fn clearance_json(planner: &Planner, c: &Clearance) -> Value {
    json!({"distance_m": c.distance, "link": c.link, "obstacle": planner.obstacle_name(c.obstacle)})
}

pub(crate) fn step_json(planner: &Planner, s: &StepPlan) -> Value {
    let world = planner.world;
    let mut phases = Vec::new();
    if let (Some(r), Some(c)) = (s.retreat, s.clearance.retreat) {
        phases.push(json!({"phase": "release", "timeout_s": planner.tuning.release_timeout_s}));
        phases.push(json!({"phase": "retreat", "duration_s": r.duration(), "nearest": clearance_json(planner, &c)}));
    }
    phases.push(json!({
        "phase": "transfer",
        "duration_s": s.transfer.duration(),
        "segments": s.transfer.segment_count(),
        "nearest": clearance_json(planner, &s.clearance.transfer),
    }));
    phases.push(json!({"phase": "approach", "duration_s": s.approach.duration(), "nearest": clearance_json(planner, &s.clearance.approach)}));
    phases.push(json!({"phase": "latch", "timeout_s": planner.tuning.latch_timeout_s, "attempts": planner.tuning.latch_attempts}));
    json!({
        "base": world.bases[s.target_base].name,
        "from": world.bases[s.before.support_base].name,
        "swing_end": s.before.swing().index(),
        "phases": phases,
        "motion_s": s.motion_duration(),
        "nearest": clearance_json(planner, &s.clearance.least()),
        "margin_m": planner.tuning.clearance_margin,
    })
}

/// `armctl walk --to BASE`: the route from where the arm stands, walked as
/// one `walk` goal; refused before any motion when there is none.
pub fn walk_to(
    args: &crate::goal_commands::GoalArgs,
    setup: &Setup,
    base: &str,
) -> Result<i32, PlanCommandError> {
    let c = &args.connection;
    let (found, names) = route_for_walk(&c.instance, setup, base)?;
    let route = match found {
        Ok(route) => route,
        Err(e) => {
            if c.json {
                println!(
                    "{}",
                    json!({"accepted": false, "outcome": "rejected", "reason": e.to_string()})
                );
            } else {
                eprintln!("armctl: walk --to {base} refused before any motion: {e}");
            }
            return Ok(1);
        }
    };
    if route.steps.is_empty() {
        if c.json {
            println!(
                "{}",
                json!({"accepted": true, "outcome": "succeeded", "steps": 0})
            );
        } else {
            println!("walk --to {base}: an end already holds it (0 steps)");
        }
        return Ok(0);
    }
    let bases: Vec<String> = route.bases().iter().map(|&b| names[b].clone()).collect();
    if !c.json {
        println!("route: {} ({} step(s))", bases.join(" -> "), bases.len());
    }
    Ok(crate::goal_commands::walk(
        args,
        &bases,
        route.steps_plan_s,
    )?)
}
