//! The ROS 2 interfaces the bridge speaks beyond those a recording carries
//! (`inchworm_recording::ros2` has joint states, tf and strings): the
//! diagnostics of `diagnostic_msgs` and the `std_srvs/srv/Trigger` service,
//! with the field lists of the stock interfaces, as serde types that
//! `ros2-client` encodes as CDR.
use inchworm_recording::ros2::Header;
use serde::{Deserialize, Serialize};

/// The `diagnostic_msgs/msg/DiagnosticStatus` levels the bridge sends
/// (`STALE`, 3, is for an aggregator to say of an entry that stopped coming).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus` (`level` is a `byte`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, Serialize)]
pub struct DiagnosticArray<'a> {
    pub header: Header<'a>,
    pub status: &'a [DiagnosticStatus],
}

/// `std_msgs/msg/String` as received (the recording's is borrowed, for sending).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OwnedString {
    pub data: String,
}
impl ros2_client::Message for OwnedString {}

/// `std_srvs/srv/Trigger` request: no fields, so the one byte ROS 2's IDL
/// generator gives every empty structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_field: u8,
}
impl ros2_client::Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
impl ros2_client::Message for TriggerResponse {}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_recording::ros2::{encode_cdr, Time};

    /// The CDR layout a stock subscriber reads: the header, then the status
    /// sequence (level as one byte, strings with their NUL, the key-values).
    #[test]
    fn a_diagnostic_array_has_the_cdr_layout_of_the_ros_2_wire() {
        let status = [DiagnosticStatus {
            level: Level::Error as u8,
            name: "d".into(),
            message: String::new(),
            hardware_id: String::new(),
            values: vec![KeyValue {
                key: "k".into(),
                value: "v".into(),
            }],
        }];
        let array = DiagnosticArray {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "",
            },
            status: &status,
        };
        let mut out = Vec::new();
        encode_cdr(&mut out, "diagnostic_msgs/msg/DiagnosticArray", &array).unwrap();
        let mut expected = vec![0, 1, 0, 0];
        expected.extend(1i32.to_le_bytes());
        expected.extend(2u32.to_le_bytes());
        expected.extend(1u32.to_le_bytes()); // "\0"
        expected.push(0);
        expected.extend([0, 0, 0]); // to 16
        expected.extend(1u32.to_le_bytes()); // one status
        expected.push(2); // level
        expected.extend([0, 0, 0]); // to 24
        expected.extend(2u32.to_le_bytes());
        expected.extend(b"d\0");
        expected.extend([0, 0]); // to 32
        for _ in 0..2 {
            expected.extend(1u32.to_le_bytes());
            expected.push(0);
            expected.extend([0, 0, 0]);
        }
        expected.extend(1u32.to_le_bytes()); // one key-value
        expected.extend(2u32.to_le_bytes());
        expected.extend(b"k\0");
        expected.extend([0, 0]); // to 4
        expected.extend(2u32.to_le_bytes());
        expected.extend(b"v\0");
        assert_eq!(out, expected);
    }
}
