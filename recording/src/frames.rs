//! The tf frames of a recording. `/tf` carries the arm: `world` -> `end0` (DH
//! frame 0, as the telemetry records it), then every URDF link in its parent
//! at the measured joints (`urdf::link_transforms`), so that a viewer with the
//! URDF on `/robot_description` draws the arm. `/tf_static` carries the
//! station: `world` -> `base_<name>` (the base frame, z along its axis) ->
//! `plate_<name>` (the centre of the plate under it).
use crate::ros2::{Header, Time, Transform, TransformStamped};
use crate::telemetry_file::Tick;
use inchworm_kinematics::urdf::{link_name, link_transforms};
use inchworm_kinematics::{ArmModel, Pose, Solid, World, JOINTS};

/// The root frame of every recording.
pub const WORLD: &str = "world";

/// A name as a tf frame id: what is not a letter, digit or `_` becomes `_`.
fn frame_id(prefix: &str, name: &str) -> String {
    let clean: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    format!("{prefix}_{clean}")
}

pub fn base_frame(name: &str) -> String {
    frame_id("base", name)
}

pub fn plate_frame(name: &str) -> String {
    frame_id("plate", name)
}

/// Parent and child of every `/tf` transform, in order: `world` -> `end0`,
/// then `end0` -> `link_1` ... `link_7` -> `end1`.
pub struct ArmFrames {
    model: ArmModel,
    /// `world`, `end0`, `link_1` .. `link_7`, `end1`.
    names: Vec<String>,
}

impl ArmFrames {
    pub fn new(model: &ArmModel) -> ArmFrames {
        let mut names = vec![WORLD.to_string()];
        names.extend((0..=JOINTS + 1).map(link_name));
        ArmFrames {
            model: model.clone(),
            names,
        }
    }

    /// The poses of the tick's frames, each in its parent: `end0` in the world
    /// from the record, the links at the measured joints.
    pub fn poses(&self, tick: &Tick) -> [Pose; JOINTS + 2] {
        self.poses_at(&tick.frame0(), &tick.q_measured)
    }

    /// The frames' poses, each in its parent, with DH frame 0 at `root` in the
    /// world and the links at joints `q`.
    pub fn poses_at(&self, root: &Pose, q: &[f64; JOINTS]) -> [Pose; JOINTS + 2] {
        let links = link_transforms(&self.model, q);
        std::array::from_fn(|k| if k == 0 { *root } else { links[k - 1] })
    }

    /// The tick's `/tf` transforms, stamped `stamp`.
    pub fn transforms(&self, tick: &Tick, stamp: Time) -> Vec<TransformStamped<'_>> {
        self.transforms_at(&tick.frame0(), &tick.q_measured, stamp)
    }

    /// The `/tf` transforms with DH frame 0 at `root` and the links at `q`
    /// (the ROS 2 bridge's live arm), stamped `stamp`.
    pub fn transforms_at(
        &self,
        root: &Pose,
        q: &[f64; JOINTS],
        stamp: Time,
    ) -> Vec<TransformStamped<'_>> {
        self.poses_at(root, q)
            .iter()
            .enumerate()
            .map(|(k, pose)| TransformStamped {
                header: Header {
                    stamp,
                    frame_id: &self.names[k],
                },
                child_frame_id: &self.names[k + 1],
                transform: Transform::from_pose(pose),
            })
            .collect()
    }
}

/// One static transform: parent, child, the child's pose in the parent.
pub struct StaticFrame {
    pub parent: String,
    pub child: String,
    pub pose: Pose,
}

/// The station's frames: every base in the world, every plate in its base.
pub fn station_frames(world: &World) -> Vec<StaticFrame> {
    let mut out = Vec::new();
    for base in &world.bases {
        let frame = base.frame(0.0);
        out.push(StaticFrame {
            parent: WORLD.to_string(),
            child: base_frame(&base.name),
            pose: frame,
        });
        out.push(StaticFrame {
            parent: base_frame(&base.name),
            child: plate_frame(&base.name),
            pose: frame.inverse() * Solid::plate_under(base).pose,
        });
    }
    out
}

/// The static frames as `/tf_static` transforms, stamped `stamp`.
pub fn stamped(frames: &[StaticFrame], stamp: Time) -> Vec<TransformStamped<'_>> {
    frames
        .iter()
        .map(|f| TransformStamped {
            header: Header {
                stamp,
                frame_id: &f.parent,
            },
            child_frame_id: &f.child,
            transform: Transform::from_pose(&f.pose),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_kinematics::{ArmEnd, Chain, JointVector};
    use inchworm_protocol::PhaseCode;

    #[test]
    fn the_tf_chain_from_the_world_ends_at_end_1() {
        let model = ArmModel::preset("default").unwrap();
        let q = [0.3, -0.7, 1.1, 0.4, -0.2, 0.9, -1.3];
        let root = Pose::translation(0.5, -0.25, 1.0)
            * nalgebra::UnitQuaternion::from_euler_angles(0.3, 0.2, -0.4);
        let far = root * Chain::new(&model, ArmEnd::End0).fk(&JointVector::from(q));
        let (end_position, end0_orientation) = Tick::end_fields(&root, &far);
        let tick = Tick {
            wall_ns: 0,
            t_s: 0.0,
            q_set: q,
            q_measured: q,
            end_position,
            end0_orientation,
            ..Tick::sample(1, PhaseCode::Idle)
        };
        let frames = ArmFrames::new(&model);
        let stamped = frames.transforms(&tick, Time { sec: 0, nanosec: 0 });
        assert_eq!(stamped.len(), 9);
        assert_eq!(stamped[0].header.frame_id, "world");
        assert_eq!(stamped[8].child_frame_id, "end1");
        for pair in stamped.windows(2) {
            assert_eq!(pair[0].child_frame_id, pair[1].header.frame_id);
        }
        let chained = frames
            .poses(&tick)
            .iter()
            .fold(Pose::identity(), |acc, p| acc * p);
        assert!((chained.translation.vector - far.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn a_plate_sits_under_its_base_along_the_base_axis() {
        let world = World::preset("default").unwrap();
        let frames = station_frames(&world);
        assert_eq!(frames.len(), 2 * world.bases.len());
        let plate = &frames[1].pose;
        let depth = inchworm_kinematics::solids::PLATE_THICKNESS / 2.0;
        assert!(
            (plate.translation.vector - nalgebra::Vector3::new(0.0, 0.0, -depth)).norm() < 1e-12
        );
        assert_eq!(frames[1].parent, base_frame(&world.bases[0].name));
    }
}
