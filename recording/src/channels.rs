//! The channels of a run and the one encoding of a tick into their messages,
//! whatever carries them: `run.mcap` ([`crate::RunRecording`]) and the live
//! Foxglove WebSocket feed (`armctl view --foxglove`) both hand a
//! [`TickEncoder`] their ticks and take the encoded messages through a
//! [`MessageSink`].
//!
//! | topic | encoding | type | rate |
//! |---|---|---|---|
//! | `/joint_states` | CDR | `sensor_msgs/msg/JointState` (measured) | every tick |
//! | `/joint_commands` | CDR | `sensor_msgs/msg/JointState` (setpoints) | every tick |
//! | `/tf` | CDR | `tf2_msgs/msg/TFMessage` (`frames::ArmFrames`) | every [`TF_PERIOD_NS`] |
//! | `/tf_static` | CDR | `tf2_msgs/msg/TFMessage` (bases, plates) | once |
//! | `/robot_description` | CDR | `std_msgs/msg/String` (the URDF) | once |
//! | `/inchworm/status` | JSON | `inchworm.Status` | every [`TF_PERIOD_NS`] and on a change |
//! | `/inchworm/events` | JSON | `inchworm.Event` (`run_events::events_between`) | as they happen |
//! | `/inchworm/goals` | JSON | `inchworm.Goal` | a goal's start and end |
//! | `/scene` | JSON | `foxglove.SceneUpdate` (plates, solids) | once |
use crate::frames::{self, ArmFrames};
use crate::recording::GoalNote;
use crate::ros2::{self, EncodeError, Header, JointState, MessageType, StringMessage, Time};
use crate::run_events::events_between;
use crate::scene;
use crate::telemetry_file::Tick;
use inchworm_kinematics::urdf::{joint_name, to_urdf};
use inchworm_kinematics::{ArmModel, World, JOINTS};
use serde::Serialize;
use serde_json::json;

/// The topics of a run, in the order their channels are made.
pub const TOPICS: [&str; 9] = [
    "/joint_states",
    "/joint_commands",
    "/tf",
    "/tf_static",
    "/robot_description",
    "/inchworm/status",
    "/inchworm/events",
    "/inchworm/goals",
    "/scene",
];

/// One of [`TOPICS`], by what it carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    JointStates = 0,
    JointCommands,
    Tf,
    TfStatic,
    RobotDescription,
    Status,
    Events,
    Goals,
    Scene,
}

impl Topic {
    pub const ALL: [Topic; 9] = [
        Topic::JointStates,
        Topic::JointCommands,
        Topic::Tf,
        Topic::TfStatic,
        Topic::RobotDescription,
        Topic::Status,
        Topic::Events,
        Topic::Goals,
        Topic::Scene,
    ];

    pub fn name(self) -> &'static str {
        TOPICS[self as usize]
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// The fields of a `/inchworm/status` message.
pub const STATUS_FIELDS: [&str; 8] = [
    "tick",
    "t_s",
    "phase",
    "support_end",
    "magnet_on",
    "latched",
    "fault",
    "tracking_error_rad",
];

/// `/tf` and the status are written once per this many ns of the run (100 Hz):
/// enough for a viewer, a tenth of the joint states' size at 1 kHz.
pub const TF_PERIOD_NS: u64 = 10_000_000;

/// A channel as both carriers declare it: topic, encodings and schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    pub topic: Topic,
    pub message_encoding: &'static str,
    pub schema_name: &'static str,
    pub schema_encoding: &'static str,
    pub schema: Vec<u8>,
}

fn json_schema(title: &str, properties: serde_json::Value) -> Vec<u8> {
    serde_json::to_vec(&json!({"title": title, "type": "object", "properties": properties}))
        .expect("a schema serialises")
}

/// Every channel of a run, in [`Topic::ALL`]'s order.
pub fn channel_specs() -> Vec<ChannelSpec> {
    let ros = |topic, kind: &MessageType| ChannelSpec {
        topic,
        message_encoding: ros2::MESSAGE_ENCODING,
        schema_name: kind.name,
        schema_encoding: ros2::SCHEMA_ENCODING,
        schema: kind.schema_text().into_bytes(),
    };
    let json_channel = |topic, name, schema| ChannelSpec {
        topic,
        message_encoding: "json",
        schema_name: name,
        schema_encoding: "jsonschema",
        schema,
    };
    let string = json!({"type": "string"});
    let number = json!({"type": "number"});
    let integer = json!({"type": "integer"});
    let pair =
        |t: &serde_json::Value| json!({"type": "array", "items": t, "minItems": 2, "maxItems": 2});
    let boolean = json!({"type": "boolean"});
    let status_schema = json_schema(
        "inchworm.Status",
        json!({
            "tick": integer, "t_s": number, "phase": string, "support_end": integer,
            "magnet_on": pair(&boolean), "latched": pair(&boolean), "fault": string,
            "tracking_error_rad": number,
        }),
    );
    let event_schema = json_schema(
        "inchworm.Event",
        json!({"tick": integer, "t_s": number, "label": string}),
    );
    let goal_schema = json_schema(
        "inchworm.Goal",
        json!({"goal_id": integer, "state": string, "detail": string}),
    );
    let scene_schema = serde_json::to_vec(&scene::schema()).expect("a schema serialises");
    vec![
        ros(Topic::JointStates, &ros2::JOINT_STATE),
        ros(Topic::JointCommands, &ros2::JOINT_STATE),
        ros(Topic::Tf, &ros2::TF_MESSAGE),
        ros(Topic::TfStatic, &ros2::TF_MESSAGE),
        ros(Topic::RobotDescription, &ros2::STRING),
        json_channel(Topic::Status, "inchworm.Status", status_schema),
        json_channel(Topic::Events, "inchworm.Event", event_schema),
        json_channel(Topic::Goals, "inchworm.Goal", goal_schema),
        json_channel(Topic::Scene, scene::SCHEMA_NAME, scene_schema),
    ]
}

/// `message` as CDR (into `buffer`) on `topic`.
fn send_cdr<S: MessageSink, T: Serialize>(
    buffer: &mut Vec<u8>,
    sink: &mut S,
    topic: Topic,
    log_time: u64,
    kind: &MessageType,
    message: &T,
) -> Result<(), S::Error> {
    ros2::encode_cdr(buffer, kind.name, message)?;
    sink.message(topic, log_time, buffer)
}

/// Where encoded messages go: a file's channels or a server's.
pub trait MessageSink {
    type Error: From<EncodeError>;
    /// One message on `topic`, logged at `log_time` (ns since the epoch).
    fn message(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> Result<(), Self::Error>;
}

/// Turns ticks into the messages of every channel, remembering what the
/// channels need across ticks (the previous tick for changes and events,
/// when `/tf` is next due).
pub struct TickEncoder {
    frames: ArmFrames,
    joint_names: Vec<String>,
    world: World,
    urdf: String,
    previous: Option<Tick>,
    next_tf_ns: u64,
    buffer: Vec<u8>,
}

impl TickEncoder {
    pub fn new(model: &ArmModel, world: &World) -> TickEncoder {
        TickEncoder {
            frames: ArmFrames::new(model),
            joint_names: (1..=JOINTS).map(joint_name).collect(),
            world: world.clone(),
            urdf: to_urdf(model),
            previous: None,
            next_tf_ns: 0,
            buffer: Vec::with_capacity(4096),
        }
    }

    /// The last tick encoded, if any.
    pub fn previous(&self) -> Option<&Tick> {
        self.previous.as_ref()
    }

    fn json<S: MessageSink>(
        sink: &mut S,
        topic: Topic,
        log_time: u64,
        value: &serde_json::Value,
    ) -> Result<(), S::Error> {
        let data = serde_json::to_vec(value).expect("JSON serialises");
        sink.message(topic, log_time, &data)
    }

    /// The station (`/tf_static`), the URDF (`/robot_description`) and the
    /// scene: what a viewer needs once, before the ticks (written before the
    /// first tick; a live feed sends them again to every new subscriber).
    pub fn statics<S: MessageSink>(&mut self, log_time: u64, sink: &mut S) -> Result<(), S::Error> {
        let stamp = Time::from_ns(log_time);
        let station = frames::station_frames(&self.world);
        let transforms = frames::stamped(&station, stamp);
        let tf_static = ros2::TfMessage {
            transforms: &transforms,
        };
        let buffer = &mut self.buffer;
        send_cdr(
            buffer,
            sink,
            Topic::TfStatic,
            log_time,
            &ros2::TF_MESSAGE,
            &tf_static,
        )?;
        let urdf = StringMessage { data: &self.urdf };
        send_cdr(
            buffer,
            sink,
            Topic::RobotDescription,
            log_time,
            &ros2::STRING,
            &urdf,
        )?;
        let update = scene::station_update(&self.world, log_time);
        Self::json(sink, Topic::Scene, log_time, &update)
    }

    /// One tick's messages, logged at `log_time`: the joint states and
    /// commands always, `/tf` and the status when due or changed, the events
    /// since the previous tick; the statics first, before the first tick.
    pub fn tick<S: MessageSink>(
        &mut self,
        tick: &Tick,
        log_time: u64,
        sink: &mut S,
    ) -> Result<(), S::Error> {
        let stamp = Time::from_ns(log_time);
        let previous = self.previous.replace(*tick);
        if previous.is_none() {
            self.statics(log_time, sink)?;
        }
        let names = std::mem::take(&mut self.joint_names);
        let none: &[f64] = &[];
        // A backend without torques reports zeros: its joint states carry no efforts.
        let effort = tick.effort.filter(|e| e.iter().any(|v| *v != 0.0));
        let measured = JointState {
            header: Header {
                stamp,
                frame_id: "",
            },
            name: &names,
            position: &tick.q_measured,
            velocity: tick.qd_measured.as_ref().map_or(none, |v| v.as_slice()),
            effort: effort.as_ref().map_or(none, |v| v.as_slice()),
        };
        let commanded = JointState {
            position: &tick.q_set,
            velocity: none,
            effort: none,
            ..measured.clone()
        };
        let buffer = &mut self.buffer;
        let kind = &ros2::JOINT_STATE;
        let written = send_cdr(buffer, sink, Topic::JointStates, log_time, kind, &measured)
            .and_then(|()| {
                send_cdr(
                    buffer,
                    sink,
                    Topic::JointCommands,
                    log_time,
                    kind,
                    &commanded,
                )
            });
        self.joint_names = names;
        written?;

        let changed = previous.is_none_or(|p| {
            p.phase != tick.phase
                || p.fault != tick.fault
                || p.latched != tick.latched
                || p.magnet_on != tick.magnet_on
                || p.support_end != tick.support_end
        });
        let periodic = tick.wall_ns >= self.next_tf_ns;
        if periodic {
            self.next_tf_ns = tick.wall_ns.saturating_add(TF_PERIOD_NS);
            let transforms = self.frames.transforms(tick, stamp);
            let tf = ros2::TfMessage {
                transforms: &transforms,
            };
            send_cdr(
                &mut self.buffer,
                sink,
                Topic::Tf,
                log_time,
                &ros2::TF_MESSAGE,
                &tf,
            )?;
        }
        if periodic || changed {
            let tracking = tick
                .q_set
                .iter()
                .zip(&tick.q_measured)
                .map(|(s, m)| (s - m).abs())
                .fold(0.0, f64::max);
            let status = json!({
                "tick": tick.tick,
                "t_s": tick.t_s,
                "phase": tick.phase.name(),
                "support_end": tick.support_end,
                "magnet_on": tick.magnet_on,
                "latched": tick.latched,
                "fault": tick.fault.name(),
                "tracking_error_rad": tracking,
            });
            Self::json(sink, Topic::Status, log_time, &status)?;
        }
        if let Some(previous) = previous {
            for event in events_between(&previous, tick, &self.world) {
                let event = json!({"tick": tick.tick, "t_s": event.t, "label": event.label});
                Self::json(sink, Topic::Events, log_time, &event)?;
            }
        }
        Ok(())
    }

    /// A goal's start or end on `/inchworm/goals`.
    pub fn goal<S: MessageSink>(
        &mut self,
        note: &GoalNote,
        log_time: u64,
        sink: &mut S,
    ) -> Result<(), S::Error> {
        let value = serde_json::to_value(note).expect("a goal note serialises");
        Self::json(sink, Topic::Goals, log_time, &value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_specs_are_the_topics_in_order() {
        let specs = channel_specs();
        let topics: Vec<&str> = specs.iter().map(|s| s.topic.name()).collect();
        assert_eq!(topics, TOPICS);
        for (k, spec) in specs.iter().enumerate() {
            assert_eq!(spec.topic.index(), k);
            assert_eq!(Topic::ALL[k], spec.topic);
        }
        assert_eq!(specs[0].schema_name, "sensor_msgs/msg/JointState");
        assert_eq!(specs[8].schema_name, "foxglove.SceneUpdate");
    }
}
