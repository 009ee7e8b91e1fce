//! Offline commands that need no daemon: fk, ik, model, bases.
use clap::{Args, Subcommand};
use inchworm_kinematics::{
    residuals, solve_closed_form, urdf::to_urdf, ArmEnd, ArmModel, Chain, JointVector, LockedJoint,
    Pose, World, JOINTS,
};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde_json::json;

/// Exit code for bad input (wrong count, not a number, unknown arm, bad lock).
const BAD_INPUT: i32 = 2;
/// Exit code when the command ran but has no answer (no IK branch).
const NO_ANSWER: i32 = 1;

#[derive(Debug, Args)]
pub struct ArmArgs {
    /// Arm model: a preset name (default, seed) or a TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "default")]
    arm: String,
    /// Which end is the chain's base: 0 (next to joint 1) or 1 (next to joint 7).
    #[arg(long, value_name = "END", default_value = "0")]
    base_end: String,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Subcommand)]
pub enum OfflineCommand {
    /// Forward kinematics: the far end's pose in the base end's frame.
    ///
    /// Joint values Q1..Q7 in radians, model numbering (joint 1 next to end 0).
    /// `--json` prints `position` ([x, y, z], m) and `matrix` (4x4, row-major).
    #[command(allow_negative_numbers = true)]
    Fk {
        #[command(flatten)]
        arm: ArmArgs,
        /// Seven joint values (rad).
        #[arg(value_name = "Q", num_args = 0.., allow_negative_numbers = true)]
        q: Vec<String>,
    },
    /// Closed-form IK with an end joint locked: every branch with its residuals.
    ///
    /// The target is the far end's pose in the base end's frame: position
    /// X Y Z (m) and rotation R = Rz(RZ) * Ry(RY) * Rx(RX) (radians).
    /// Joint vectors are printed in model numbering (joint 1 next to end 0).
    #[command(allow_negative_numbers = true)]
    Ik {
        #[command(flatten)]
        arm: ArmArgs,
        /// The locked joint, numbered from the chain's base: 1 (next to the
        /// base) or 7 (next to the far end), and its value in rad.
        #[arg(long, value_name = "J=VALUE", default_value = "1=0")]
        lock: String,
        /// X Y Z RX RY RZ (m, rad).
        #[arg(value_name = "POSE", num_args = 0.., allow_negative_numbers = true)]
        pose: Vec<String>,
    },
    /// The arm model: DH table, limits and span (`span_m` in JSON); `--urdf` writes URDF.
    Model {
        #[command(flatten)]
        arm: ArmArgs,
        /// Write the arm as URDF to standard output.
        #[arg(long)]
        urdf: bool,
    },
    /// The docking bases of a world, in order (name, position, axis).
    Bases {
        /// World: a preset name (default) or a TOML file.
        #[arg(long, value_name = "NAME|FILE", default_value = "default")]
        world: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Bad input, said for people.
struct BadInput(String);

fn parse_numbers(values: &[String], count: usize, what: &str) -> Result<Vec<f64>, BadInput> {
    if values.len() != count {
        return Err(BadInput(format!(
            "expected {count} numbers ({what}), got {}",
            values.len()
        )));
    }
    values
        .iter()
        .map(|v| match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(BadInput(format!("`{v}` is not a finite number"))),
            Err(_) => Err(BadInput(format!("`{v}` is not a number"))),
        })
        .collect()
}

fn load_arm(args: &ArmArgs) -> Result<(ArmModel, Chain), BadInput> {
    let model = ArmModel::load(&args.arm).map_err(|e| BadInput(e.to_string()))?;
    let end = match args.base_end.as_str() {
        "0" => ArmEnd::End0,
        "1" => ArmEnd::End1,
        other => {
            return Err(BadInput(format!(
                "--base-end must be 0 or 1, got `{other}`"
            )))
        }
    };
    let chain = Chain::new(&model, end);
    Ok((model, chain))
}

fn parse_lock(text: &str) -> Result<LockedJoint, BadInput> {
    let Some((joint, value)) = text.split_once('=') else {
        return Err(BadInput(format!(
            "--lock wants J=VALUE (J is 1 or 7), got `{text}`"
        )));
    };
    let value = match value.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => v,
        _ => {
            return Err(BadInput(format!(
                "--lock value `{value}` is not a finite number"
            )))
        }
    };
    match joint.trim() {
        "1" => Ok(LockedJoint::Base(value)),
        "7" => Ok(LockedJoint::Tip(value)),
        other => Err(BadInput(format!(
            "--lock joint must be an end joint, 1 or 7 (numbered from the base), got `{other}`"
        ))),
    }
}

fn matrix_rows(pose: &Pose) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn fk(arm: &ArmArgs, q: &[String]) -> Result<i32, BadInput> {
    let (model, chain) = load_arm(arm)?;
    let q = JointVector::from_column_slice(&parse_numbers(q, JOINTS, "Q1..Q7, rad")?);
    for (i, (v, l)) in q.iter().zip(model.limits.iter()).enumerate() {
        if !(l.min..=l.max).contains(v) {
            eprintln!(
                "armctl: warning: joint {} = {v} rad is outside its limits {}..{} rad; the arm cannot take this pose",
                i + 1,
                l.min,
                l.max
            );
        }
    }
    let pose = chain.fk(&q);
    let p = pose.translation.vector;
    let rows = matrix_rows(&pose);
    if arm.json {
        println!("{}", json!({ "position": [p.x, p.y, p.z], "matrix": rows }));
    } else {
        let (rx, ry, rz) = pose.rotation.euler_angles();
        println!("position (m): {:.6} {:.6} {:.6}", p.x, p.y, p.z);
        println!("rotation (rad, R = Rz*Ry*Rx): rx {rx:.6} ry {ry:.6} rz {rz:.6}");
        println!("matrix:");
        for row in rows {
            println!(
                "  {:>10.6} {:>10.6} {:>10.6} {:>10.6}",
                row[0], row[1], row[2], row[3]
            );
        }
    }
    Ok(0)
}

fn ik(arm: &ArmArgs, lock: &str, pose: &[String]) -> Result<i32, BadInput> {
    let (model, chain) = load_arm(arm)?;
    let lock = parse_lock(lock)?;
    let v = parse_numbers(pose, 6, "X Y Z RX RY RZ, m and rad")?;
    let target = Pose::from_parts(
        Translation3::from(Vector3::new(v[0], v[1], v[2])),
        UnitQuaternion::from_euler_angles(v[3], v[4], v[5]),
    );
    match solve_closed_form(&chain, &model.limits, &target, lock) {
        Ok(all) => {
            let branches: Vec<_> = all
                .as_slice()
                .iter()
                .map(|q| {
                    let (position, rotation) = residuals(&chain, q, &target);
                    (q, position, rotation)
                })
                .collect();
            if arm.json {
                let solutions: Vec<_> = branches
                    .iter()
                    .map(|(q, p, r)| json!({ "q": q.as_slice(), "position_residual": p, "rotation_residual": r }))
                    .collect();
                println!("{}", json!({ "solutions": solutions }));
            } else {
                println!(
                    "{} branch(es), joint values in rad, model numbering:",
                    branches.len()
                );
                for (i, (q, p, r)) in branches.iter().enumerate() {
                    let values: Vec<String> = q.iter().map(|x| format!("{x:>9.5}")).collect();
                    println!(
                        "  {}: [{}]  residuals {p:.1e} m {r:.1e} rad",
                        i + 1,
                        values.join(" ")
                    );
                }
            }
            Ok(0)
        }
        Err(e) => {
            if arm.json {
                println!("{}", json!({ "solutions": [], "reason": e.to_string() }));
            } else {
                eprintln!("armctl: no solution: {e}");
            }
            Ok(NO_ANSWER)
        }
    }
}

fn model(arm: &ArmArgs, urdf: bool) -> Result<i32, BadInput> {
    let (model, _) = load_arm(arm)?;
    if urdf {
        print!("{}", to_urdf(&model));
        return Ok(0);
    }
    let span = model.span();
    if arm.json {
        let joints: Vec<_> = (0..JOINTS)
            .map(|i| {
                let (r, l) = (&model.rows[i], &model.limits[i]);
                json!({
                    "joint": i + 1, "a": r.a, "alpha": r.alpha, "d": r.d, "offset": r.offset, "sign": r.sign,
                    "min": l.min, "max": l.max, "max_velocity": l.max_velocity, "max_acceleration": l.max_acceleration,
                })
            })
            .collect();
        println!(
            "{}",
            json!({ "name": model.name, "joints": joints, "span_m": span })
        );
    } else {
        println!(
            "arm `{}`: standard DH, A_i = Rz(offset + sign*q_i) Tz(d) Tx(a) Rx(alpha)",
            model.name
        );
        println!(
            "{:>2} {:>8} {:>9} {:>8} {:>9} {:>5} {:>8} {:>8} {:>8} {:>9}",
            "i", "a (m)", "alpha", "d (m)", "offset", "sign", "min", "max", "vel", "acc"
        );
        for i in 0..JOINTS {
            let (r, l) = (&model.rows[i], &model.limits[i]);
            println!(
                "{:>2} {:>8.4} {:>9.5} {:>8.4} {:>9.5} {:>5} {:>8.3} {:>8.3} {:>8.3} {:>9.3}",
                i + 1,
                r.a,
                r.alpha,
                r.d,
                r.offset,
                r.sign,
                l.min,
                l.max,
                l.max_velocity,
                l.max_acceleration
            );
        }
        println!(
            "span: {span:.4} m (largest distance between the two end frames over the joint range)"
        );
    }
    Ok(0)
}

fn bases(world: &str, as_json: bool) -> Result<i32, BadInput> {
    let world = World::load(world).map_err(|e| BadInput(e.to_string()))?;
    if as_json {
        let bases: Vec<_> = world
            .bases
            .iter()
            .map(|b| {
                json!({
                    "name": b.name,
                    "position": [b.position.x, b.position.y, b.position.z],
                    "axis": [b.axis.x, b.axis.y, b.axis.z],
                })
            })
            .collect();
        println!("{}", json!({ "world": world.name, "bases": bases }));
    } else {
        println!(
            "world `{}`: {} bases in order (the arm starts on the first)",
            world.name,
            world.bases.len()
        );
        for (i, b) in world.bases.iter().enumerate() {
            println!(
                "  {}. {:<12} position ({:.3}, {:.3}, {:.3}) m  axis ({:.3}, {:.3}, {:.3})",
                i + 1,
                b.name,
                b.position.x,
                b.position.y,
                b.position.z,
                b.axis.x,
                b.axis.y,
                b.axis.z
            );
        }
    }
    Ok(0)
}

/// Runs the command; returns the process exit code.
pub fn run(cmd: OfflineCommand) -> i32 {
    let result = match &cmd {
        OfflineCommand::Fk { arm, q } => fk(arm, q),
        OfflineCommand::Ik { arm, lock, pose } => ik(arm, lock, pose),
        OfflineCommand::Model { arm, urdf } => model(arm, *urdf),
        OfflineCommand::Bases { world, json } => bases(world, *json),
    };
    match result {
        Ok(code) => code,
        Err(BadInput(message)) => {
            eprintln!("armctl: {message}");
            BAD_INPUT
        }
    }
}
