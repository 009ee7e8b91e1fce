//! The ROS 2 messages a recording carries, in the encoding ROS 2 bags use:
//! CDR (little endian, with the 4-byte encapsulation header) for the data,
//! the `.msg` text (with every nested type after a line of `=`) for the schema.
//! The field lists are those of the standard interfaces `sensor_msgs`,
//! `tf2_msgs`, `geometry_msgs`, `std_msgs` and `builtin_interfaces`.
use serde::Serialize;
use thiserror::Error;

/// The schema encoding of ROS 2 `.msg` text.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// The message encoding of ROS 2 CDR data.
pub const MESSAGE_ENCODING: &str = "cdr";

const SEPARATOR: &str =
    "================================================================================\n";

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
const TRANSFORM: &str = "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n";
const TRANSFORM_STAMPED: &str =
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n";

/// A message type: its name as ROS 2 writes it and its schema text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageType {
    pub name: &'static str,
    main: &'static str,
    nested: &'static [(&'static str, &'static str)],
}

impl MessageType {
    /// The `.msg` text with its nested definitions, as a bag's schema.
    pub fn schema_text(&self) -> String {
        let mut out = self.main.to_string();
        for (name, text) in self.nested {
            out.push_str(SEPARATOR);
            out.push_str("MSG: ");
            out.push_str(name);
            out.push('\n');
            out.push_str(text);
        }
        out
    }
}

pub const JOINT_STATE: MessageType = MessageType {
    name: "sensor_msgs/msg/JointState",
    main: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    nested: &[("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME)],
};

pub const TF_MESSAGE: MessageType = MessageType {
    name: "tf2_msgs/msg/TFMessage",
    main: "geometry_msgs/TransformStamped[] transforms\n",
    nested: &[
        ("geometry_msgs/TransformStamped", TRANSFORM_STAMPED),
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
        ("geometry_msgs/Transform", TRANSFORM),
        ("geometry_msgs/Vector3", VECTOR3),
        ("geometry_msgs/Quaternion", QUATERNION),
    ],
};

pub const STRING: MessageType = MessageType {
    name: "std_msgs/msg/String",
    main: "string data\n",
    nested: &[],
};

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch as ROS time (seconds saturate past 2038).
    pub fn from_ns(ns: u64) -> Time {
        Time {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Header<'a> {
    pub stamp: Time,
    pub frame_id: &'a str,
}

#[derive(Debug, Clone, Serialize)]
pub struct JointState<'a> {
    pub header: Header<'a>,
    pub name: &'a [String],
    pub position: &'a [f64],
    pub velocity: &'a [f64],
    pub effort: &'a [f64],
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

impl Transform {
    pub fn from_pose(pose: &nalgebra::Isometry3<f64>) -> Transform {
        let t = pose.translation.vector;
        let r = pose.rotation;
        Transform {
            translation: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: Quaternion {
                x: r.i,
                y: r.j,
                z: r.k,
                w: r.w,
            },
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct TransformStamped<'a> {
    pub header: Header<'a>,
    pub child_frame_id: &'a str,
    pub transform: Transform,
}

#[derive(Debug, Clone, Serialize)]
pub struct TfMessage<'a> {
    pub transforms: &'a [TransformStamped<'a>],
}

#[derive(Debug, Clone, Serialize)]
pub struct StringMessage<'a> {
    pub data: &'a str,
}

#[derive(Debug, Error)]
#[error("cannot encode a {type_name} as CDR: {reason}")]
pub struct EncodeError {
    pub type_name: &'static str,
    pub reason: String,
}

/// `message` as ROS 2 CDR into `out` (cleared first): the little-endian
/// encapsulation header, then the fields aligned from the end of the header.
pub fn encode_cdr<T: Serialize>(
    out: &mut Vec<u8>,
    type_name: &'static str,
    message: &T,
) -> Result<(), EncodeError> {
    out.clear();
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut *out, message).map_err(|e| {
        EncodeError {
            type_name,
            reason: e.to_string(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CDR by hand for one small message: the layout the readers expect
    /// (lengths as u32 counting the string's NUL, doubles aligned to 8 from the
    /// end of the encapsulation header).
    #[test]
    fn a_joint_state_has_the_cdr_layout_of_the_ros_2_wire() {
        let names = ["jjjjjj".to_string()];
        let mut out = Vec::new();
        let message = JointState {
            header: Header {
                stamp: Time { sec: 3, nanosec: 4 },
                frame_id: "w",
            },
            name: &names,
            position: &[1.5],
            velocity: &[],
            effort: &[],
        };
        encode_cdr(&mut out, JOINT_STATE.name, &message).unwrap();
        let mut expected = vec![0, 1, 0, 0];
        expected.extend(3i32.to_le_bytes());
        expected.extend(4u32.to_le_bytes());
        expected.extend(2u32.to_le_bytes()); // "w\0"
        expected.extend(b"w\0");
        expected.extend([0, 0]); // the sequence length aligned to 4 (body offset 16)
        expected.extend(1u32.to_le_bytes());
        expected.extend(7u32.to_le_bytes());
        expected.extend(b"jjjjjj\0");
        expected.push(0); // to 32
        expected.extend(1u32.to_le_bytes()); // one position
        expected.extend([0, 0, 0, 0]); // the double aligned to 8 (body offset 40)
        expected.extend(1.5f64.to_le_bytes());
        expected.extend(0u32.to_le_bytes());
        expected.extend(0u32.to_le_bytes());
        assert_eq!(out, expected);
    }

    #[test]
    fn every_nested_type_of_a_schema_follows_one_separator_line() {
        let text = TF_MESSAGE.schema_text();
        assert_eq!(text.matches("\nMSG: ").count(), 6);
        for (name, _) in TF_MESSAGE.nested {
            assert!(
                text.contains(&format!("{SEPARATOR}MSG: {name}\n")),
                "{name}"
            );
        }
        assert_eq!(STRING.schema_text(), "string data\n");
    }
}
