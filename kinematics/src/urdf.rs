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

pub fn to_urdf(model: &ArmModel) -> String {
    let mut out = String::new();
    let name = model.name.replace(
        |c: char| !c.is_ascii_alphanumeric() && c != '_' && c != '-',
        "_",
    );
    let _ = writeln!(out, "<?xml version=\"1.0\"?>");
    let _ = writeln!(out, "<!-- Inchworm arm `{name}`: standard DH exported by inchworm-kinematics; end0 = DH frame 0, end1 = DH frame 7 -->");
    let _ = writeln!(out, "<robot name=\"inchworm_{name}\">");
    let link_name = |i: usize| match i {
        0 => "end0".to_string(),
        i if i == JOINTS + 1 => "end1".to_string(),
        i => format!("link_{i}"),
    };
    for i in 0..=JOINTS + 1 {
        let _ = writeln!(out, "  <link name=\"{}\"/>", link_name(i));
    }
    for i in 1..=JOINTS {
        let row = &model.rows[i - 1];
        let limits = &model.limits[i - 1];
        let joint_origin = if i == 1 {
            Pose::identity()
        } else {
            dh_constant(&model.rows[i - 2])
        };
        let _ = writeln!(out, "  <joint name=\"joint_{i}\" type=\"revolute\">");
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
    let _ = writeln!(out, "    {}", origin(&dh_constant(&model.rows[JOINTS - 1])));
    let _ = writeln!(out, "  </joint>");
    let _ = writeln!(out, "</robot>");
    out
}
