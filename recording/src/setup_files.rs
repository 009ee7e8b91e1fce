//! The arm and world a run used, as TOML files of the formats `--arm` and
//! `--world` read (`config/arms`, `config/worlds`), for the recording's
//! attachments: a run loaded from a preset has no file of its own, and a file
//! may have changed since, so they are written from the loaded model and world.
//! Numbers are written in Rust's shortest round-trip form.
use inchworm_kinematics::{ArmModel, World};
use serde::Serialize;

#[derive(Serialize)]
struct ArmFile<'a> {
    name: &'a str,
    payload_kg: f64,
    joint: Vec<JointEntry>,
}

#[derive(Serialize)]
struct JointEntry {
    a: f64,
    alpha: f64,
    d: f64,
    offset: f64,
    sign: f64,
    min: f64,
    max: f64,
    max_velocity: f64,
    max_acceleration: f64,
    radius: f64,
    mass: f64,
    inertia: [f64; 3],
}

#[derive(Serialize)]
struct WorldFile<'a> {
    name: &'a str,
    start_roll: f64,
    home: [f64; 7],
    envelope: Envelope,
    base: Vec<BaseEntry<'a>>,
    solid: Vec<SolidEntry<'a>>,
}

#[derive(Serialize)]
struct Envelope {
    position_tolerance: f64,
    angle_tolerance: f64,
}

#[derive(Serialize)]
struct BaseEntry<'a> {
    name: &'a str,
    position: [f64; 3],
    axis: [f64; 3],
}

#[derive(Serialize)]
struct SolidEntry<'a> {
    name: &'a str,
    center: [f64; 3],
    half_extents: [f64; 3],
    axis: [f64; 3],
}

fn xyz(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The arm as an arm file.
pub fn arm_toml(model: &ArmModel) -> String {
    let joint = (0..model.rows.len())
        .map(|i| {
            let (row, limits, mass) = (&model.rows[i], &model.limits[i], &model.link_masses[i]);
            JointEntry {
                a: row.a,
                alpha: row.alpha,
                d: row.d,
                offset: row.offset,
                sign: row.sign,
                min: limits.min,
                max: limits.max,
                max_velocity: limits.max_velocity,
                max_acceleration: limits.max_acceleration,
                radius: model.link_radii[i],
                mass: mass.mass_kg,
                inertia: mass.inertia_kg_m2,
            }
        })
        .collect();
    let file = ArmFile {
        name: &model.name,
        payload_kg: model.payload_kg,
        joint,
    };
    toml::to_string(&file).expect("an arm serialises as TOML")
}

/// The world as a world file: the bases, then the solids it declares (the
/// plates under the bases are made again when it is read).
pub fn world_toml(world: &World) -> String {
    let file = WorldFile {
        name: &world.name,
        start_roll: world.start_roll,
        home: world.home,
        envelope: Envelope {
            position_tolerance: world.envelope.position_tolerance,
            angle_tolerance: world.envelope.angle_tolerance,
        },
        base: world
            .bases
            .iter()
            .map(|b| BaseEntry {
                name: &b.name,
                position: xyz(&b.position.coords),
                axis: xyz(&b.axis),
            })
            .collect(),
        solid: world.solids[world.bases.len()..]
            .iter()
            .map(|s| SolidEntry {
                name: &s.name,
                center: xyz(&s.pose.translation.vector),
                half_extents: xyz(&s.half_extents),
                axis: xyz(&(s.pose.rotation * nalgebra::Vector3::z())),
            })
            .collect(),
    };
    toml::to_string(&file).expect("a world serialises as TOML")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arm_file_written_reads_back_as_the_same_arm() {
        for name in ArmModel::preset_names() {
            let model = ArmModel::preset(name).unwrap();
            let text = arm_toml(&model);
            let back = ArmModel::from_toml_str(&text, "attachment").unwrap();
            assert_eq!(back, model, "{text}");
        }
    }

    #[test]
    fn a_world_file_written_reads_back_as_the_same_world() {
        for name in ["default", "module"] {
            let world = World::preset(name).unwrap();
            let text = world_toml(&world);
            let back = World::from_toml_str(&text, "attachment").unwrap();
            assert_eq!(
                (&back.name, back.home, back.start_roll, back.envelope),
                (&world.name, world.home, world.start_roll, world.envelope)
            );
            assert_eq!(back.bases.len(), world.bases.len());
            for (b, w) in back.bases.iter().zip(&world.bases) {
                assert_eq!(b.name, w.name);
                assert!((b.position - w.position).norm() < 1e-12);
                assert!((b.axis.into_inner() - w.axis.into_inner()).norm() < 1e-12);
            }
            assert_eq!(back.solids.len(), world.solids.len(), "{text}");
            for (b, w) in back.solids.iter().zip(&world.solids) {
                assert_eq!(b.name, w.name);
                assert!((b.pose.translation.vector - w.pose.translation.vector).norm() < 1e-12);
                assert!(
                    b.pose.rotation.angle_to(&w.pose.rotation) < 1e-9,
                    "{}",
                    w.name
                );
                assert_eq!(b.half_extents, w.half_extents);
            }
        }
    }
}
