//! Export the arm as URDF.
//!
//! The DH chain is written as `T = Rz(s1 q1) C1 Rz(s2 q2) C2 ... Rz(s7 q7) C7`
//! with `C_i = Rz(offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`: joint i's origin is
//! `C_(i-1)` (identity for joint 1), its axis is `(0, 0, sign_i)`, and a
//! fixed joint with origin `C7` carries the far end's frame (`end1`). The
//! root link `end0` is DH frame 0. Numbers are written in Rust's shortest
//! round-trip form, so the URDF reproduces the model's FK to rounding.
use crate::{chain::dh_constant, model::ArmModel, Pose, JOINTS};
use std::fmt::Write;

fn origin(pose: &Pose) -> String {
    let t = pose.translation.vector;
    let (roll, pitch, yaw) = pose.rotation.euler_angles();
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        t.x, t.y, t.z, roll, pitch, yaw
    )
}

/// The URDF link (and tf frame) of DH frame `i`, 0 to 8: `end0` (DH frame 0),
/// `link_1` .. `link_7` (the link joint i turns), `end1` (DH frame 7, fixed to link_7).
pub fn link_name(i: usize) -> String {
    match i {
        0 => "end0".to_string(),
        i if i == JOINTS + 1 => "end1".to_string(),
        i => format!("link_{i}"),
    }
}

/// The URDF name of joint `i`, 1 to 7 (as in a `sensor_msgs/JointState`).
pub fn joint_name(i: usize) -> String {
    format!("joint_{i}")
}

/// The origin of URDF joint `i` in its parent link, 1 to 8 (8: `end1_fixed`):
/// `C_(i-1)`, identity for joint 1.
pub fn joint_origin(model: &ArmModel, i: usize) -> Pose {
    if i == 1 {
        Pose::identity()
    } else {
        dh_constant(&model.rows[i - 2])
    }
}

/// Each URDF link's pose in its parent link at joints `q` (model numbering):
/// `link_1` .. `link_7` in `end0` .. `link_6`, then `end1` in `link_7`. These are
/// the transforms a tf tree of the arm carries ([`link_name`] `i + 1` in `i`);
/// their product is the model's FK, `T_0^7`.
pub fn link_transforms(model: &ArmModel, q: &[f64; JOINTS]) -> [Pose; JOINTS + 1] {
    std::array::from_fn(|k| {
        let origin = joint_origin(model, k + 1);
        if k < JOINTS {
            let turn = nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                model.rows[k].sign * q[k],
            );
            origin * nalgebra::Isometry3::from_parts(nalgebra::Translation3::identity(), turn)
        } else {
            origin
        }
    })
}

/// One cylinder `<visual>` of `length` along the direction `rpy` turns z to,
/// centred at `center`.
fn cylinder(center: [f64; 3], rpy: [f64; 3], length: f64, radius: f64) -> String {
    format!(
        "    <visual><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><geometry><cylinder radius=\"{radius}\" length=\"{length}\"/></geometry><material name=\"link\"><color rgba=\"0.8 0.55 0.2 1\"/></material></visual>\n",
        center[0], center[1], center[2], rpy[0], rpy[1], rpy[2]
    )
}

/// A link with what a viewer draws of it: link i (1 to 7) is the capsule of
/// its DH row, the `d` segment along its z axis and then the `a` segment along
/// `Rz(offset) x`, of the row's radius; the two ends are a sphere each.
fn link_element(model: &ArmModel, i: usize) -> String {
    let name = link_name(i);
    let mut visuals = String::new();
    if i == 0 || i == JOINTS + 1 {
        let radius = model.link_radii[if i == 0 { 0 } else { JOINTS - 1 }];
        visuals.push_str(&format!(
            "    <visual><geometry><sphere radius=\"{radius}\"/></geometry><material name=\"end\"><color rgba=\"0.3 0.4 0.8 1\"/></material></visual>\n"
        ));
    } else {
        let row = &model.rows[i - 1];
        let radius = model.link_radii[i - 1];
        if row.d.abs() > 1e-9 {
            visuals.push_str(&cylinder(
                [0.0, 0.0, row.d / 2.0],
                [0.0; 3],
                row.d.abs(),
                radius,
            ));
        }
        if row.a.abs() > 1e-9 {
            let (s, c) = row.offset.sin_cos();
            let half = row.a / 2.0;
            visuals.push_str(&cylinder(
                [c * half, s * half, row.d],
                [0.0, std::f64::consts::FRAC_PI_2, row.offset],
                row.a.abs(),
                radius,
            ));
        }
    }
    if visuals.is_empty() {
        format!("  <link name=\"{name}\"/>\n")
    } else {
        format!("  <link name=\"{name}\">\n{visuals}  </link>\n")
    }
}

pub fn to_urdf(model: &ArmModel) -> String {
    let mut out = String::new();
    let name = model.name.replace(
        |c: char| !c.is_ascii_alphanumeric() && c != '_' && c != '-',
        "_",
    );
    let _ = writeln!(out, "<?xml version=\"1.0\"?>");
    let _ = writeln!(out, "<!-- Inchworm arm `{name}`: standard DH exported by inchworm-kinematics; end0 = DH frame 0, end1 = DH frame 7 -->");
    let _ = writeln!(out, "<robot name=\"inchworm_{name}\">");
    for i in 0..=JOINTS + 1 {
        let _ = write!(out, "{}", link_element(model, i));
    }
    for i in 1..=JOINTS {
        let row = &model.rows[i - 1];
        let limits = &model.limits[i - 1];
        let joint_origin = joint_origin(model, i);
        let _ = writeln!(
            out,
            "  <joint name=\"{}\" type=\"revolute\">",
            joint_name(i)
        );
        let _ = writeln!(out, "    <parent link=\"{}\"/>", link_name(i - 1));
        let _ = writeln!(out, "    <child link=\"{}\"/>", link_name(i));
        let _ = writeln!(out, "    {}", origin(&joint_origin));
        let _ = writeln!(out, "    <axis xyz=\"0 0 {}\"/>", row.sign);
        let _ = writeln!(
            out,
            "    <limit lower=\"{}\" upper=\"{}\" velocity=\"{}\" effort=\"100\"/>",
            limits.min, limits.max, limits.max_velocity
        );
        let _ = writeln!(out, "  </joint>");
    }
    let _ = writeln!(out, "  <joint name=\"end1_fixed\" type=\"fixed\">");
    let _ = writeln!(out, "    <parent link=\"{}\"/>", link_name(JOINTS));
    let _ = writeln!(out, "    <child link=\"end1\"/>");
    let _ = writeln!(out, "    {}", origin(&joint_origin(model, JOINTS + 1)));
    let _ = writeln!(out, "  </joint>");
    let _ = writeln!(out, "</robot>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ArmEnd, Chain, JointVector};

    /// The tf tree of a recording is these transforms: chained, they must be the FK.
    #[test]
    fn the_link_transforms_chained_are_the_chain_fk() {
        for preset in ArmModel::preset_names() {
            let model = ArmModel::preset(preset).unwrap();
            let chain = Chain::new(&model, ArmEnd::End0);
            for seed in 0..20u32 {
                let q: [f64; JOINTS] =
                    std::array::from_fn(|k| ((seed * 7 + k as u32) as f64 * 0.77).sin() * 2.0);
                let chained = link_transforms(&model, &q)
                    .iter()
                    .fold(Pose::identity(), |acc, t| acc * t);
                let fk = chain.fk(&JointVector::from(q));
                let gap = (chained.translation.vector - fk.translation.vector).norm();
                let turn = chained.rotation.angle_to(&fk.rotation);
                assert!(
                    gap < 1e-12 && turn < 1e-12,
                    "{preset} q={q:?}: {gap} m, {turn} rad"
                );
            }
        }
    }
}
