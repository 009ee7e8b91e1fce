//! The bridge's one thread: it follows the daemon's status topic (off the
//! daemon's loop, as every reader of the status is), publishes what each new
//! status says over DDS, and runs the goals, stops and resets that come over
//! DDS through the daemon's command service, the gate armctl's commands pass.
use crate::diagnostics::{daemon_status, Seen};
use crate::messages::{
    DiagnosticArray, DiagnosticStatus, OwnedString, TriggerRequest, TriggerResponse,
};
use inchworm_kinematics::urdf::{joint_name, to_urdf};
use inchworm_kinematics::{arm_fingerprint, world_fingerprint, ArmEnd, ArmModel, World, JOINTS};
use inchworm_protocol::{
    goal_call_timeout, CallError, Command, CommandClient, Node as IoxNode, OutcomeCode, Status,
    TopicSubscriber, CALL_TIMEOUT,
};
use inchworm_recording::frames::{self, ArmFrames};
use inchworm_recording::ros2::{
    self as msg, Header, JointState, MessageType, StringMessage, TfMessage, Time,
};
use inchworm_walk_page::root_from_support;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Server,
    ServiceMapping, ServiceTypeName, Subscription,
};
use serde::Serialize;
use std::net::{IpAddr, Ipv4Addr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use thiserror::Error;

/// How often the bridge looks for a new status and for requests (the daemon
/// publishes its status every 10 ms).
const POLL: Duration = Duration::from_millis(4);
/// A status this old means the daemon is gone or stalled.
const SILENCE: Duration = Duration::from_secs(1);
/// `/diagnostics` at this period, and at once when its level changes.
const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);

/// The topics and services, in the bridge's node namespace `/`.
pub const JOINT_STATES: &str = "joint_states";
pub const TF: &str = "tf";
pub const TF_STATIC: &str = "tf_static";
pub const ROBOT_DESCRIPTION: &str = "robot_description";
pub const DIAGNOSTICS: &str = "diagnostics";
/// `std_msgs/msg/String`: one base name; a step goal.
pub const STEP: &str = "inchworm/step";
/// `std_msgs/msg/String`: base names separated by spaces; one walk goal.
pub const WALK: &str = "inchworm/walk";
/// `std_msgs/msg/String`: the daemon's answer to each goal and every goal's outcome.
pub const GOAL_RESULT: &str = "inchworm/goal_result";
/// `std_srvs/srv/Trigger`.
pub const STOP: &str = "inchworm/stop";
pub const RESET: &str = "inchworm/reset";

#[derive(Debug, Clone)]
pub struct Options {
    pub instance: String,
    pub domain_id: u16,
    /// Use only the loopback interface (discovery and data stay on this host).
    pub loopback_only: bool,
    pub service_mapping: ServiceMapping,
    pub model: ArmModel,
    pub world: World,
}

#[derive(Debug, Error)]
pub enum BridgeError {
    #[error("cannot open the daemon's iceoryx2 ports for instance `{instance}`: {reason}")]
    Daemon { instance: String, reason: String },
    #[error("cannot start DDS on domain {domain_id}: {reason}")]
    Dds { domain_id: u16, reason: String },
    #[error("cannot create the DDS {what} `{name}`: {reason}")]
    Entity {
        what: &'static str,
        name: String,
        reason: String,
    },
}

/// A recording's message type as `ros2-client` names it (`pkg/msg/Type`).
fn type_name(t: &MessageType) -> MessageTypeName {
    let (package, name) = t
        .name
        .split_once("/msg/")
        .expect("a ROS 2 message type name");
    MessageTypeName::new(package, name)
}

const DIAGNOSTIC_ARRAY: (&str, &str) = ("diagnostic_msgs", "DiagnosticArray");

fn qos(durability: Durability, depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(durability)
        .history(History::KeepLast { depth })
}

struct Dds {
    _context: Context,
    node: Node,
}

impl Dds {
    fn start(options: &Options) -> Result<Dds, BridgeError> {
        let dds_err = |e: &dyn std::fmt::Display| BridgeError::Dds {
            domain_id: options.domain_id,
            reason: e.to_string(),
        };
        let mut builder = DomainParticipantBuilder::new(options.domain_id);
        if options.loopback_only {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder.build().map_err(|e| dds_err(&e))?;
        let context = Context::from_domain_participant(participant).map_err(|e| dds_err(&e))?;
        let name = NodeName::new("/", "inchworm").map_err(|e| dds_err(&e))?;
        let node = context
            .new_node(name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| dds_err(&e))?;
        Ok(Dds {
            _context: context,
            node,
        })
    }

    /// `a/b/c` as namespace `/a/b` and base name `c`.
    fn name(name: &str) -> Result<Name, BridgeError> {
        let (namespace, base) = match name.rsplit_once('/') {
            Some((namespace, base)) => (format!("/{namespace}"), base),
            None => ("/".to_string(), name),
        };
        Name::new(&namespace, base).map_err(|e| BridgeError::Entity {
            what: "name",
            name: name.to_string(),
            reason: e.to_string(),
        })
    }

    fn publisher<M: Serialize>(
        &mut self,
        name: &str,
        type_name: MessageTypeName,
        qos: QosProfile,
    ) -> Result<Publisher<M>, BridgeError> {
        let err = |e: &dyn std::fmt::Display| BridgeError::Entity {
            what: "publisher",
            name: name.to_string(),
            reason: e.to_string(),
        };
        let topic = self
            .node
            .create_topic(&Self::name(name)?, type_name, &qos)
            .map_err(|e| err(&e))?;
        self.node
            .create_publisher(&topic, None)
            .map_err(|e| err(&e))
    }

    fn subscription(&mut self, name: &str) -> Result<Subscription<OwnedString>, BridgeError> {
        let err = |e: &dyn std::fmt::Display| BridgeError::Entity {
            what: "subscription",
            name: name.to_string(),
            reason: e.to_string(),
        };
        let qos = qos(Durability::Volatile, 10);
        let topic = self
            .node
            .create_topic(&Self::name(name)?, type_name(&msg::STRING), &qos)
            .map_err(|e| err(&e))?;
        self.node
            .create_subscription(&topic, None)
            .map_err(|e| err(&e))
    }

    fn trigger(
        &mut self,
        name: &str,
        mapping: ServiceMapping,
    ) -> Result<Server<TriggerRequest, TriggerResponse>, BridgeError> {
        let qos = qos(Durability::Volatile, 10);
        self.node
            .create_server(
                mapping,
                &Self::name(name)?,
                &ServiceTypeName::new("std_srvs", "Trigger"),
                qos.clone(),
                qos,
            )
            .map_err(|e| BridgeError::Entity {
                what: "service",
                name: name.to_string(),
                reason: e.to_string(),
            })
    }
}

/// Publishes `message`; a failed write is counted, not fatal (the next status
/// brings the next message).
fn send<M: Serialize>(publisher: &Publisher<M>, message: M, failures: &mut u64) {
    if publisher.publish(message).is_err() {
        *failures += 1;
    }
}

/// ROS time now (the wall clock).
fn now() -> Time {
    let ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    Time::from_ns(ns)
}

/// Why the daemon's arm or world is not the bridge's, if it is not.
fn setup_mismatch(s: &Status, model: &ArmModel, world: &World) -> Option<String> {
    if s.arm_fingerprint != 0 && s.arm_fingerprint != arm_fingerprint(model) {
        return Some("the daemon runs another arm than this bridge's --arm: its frames would be wrong, none are published".into());
    }
    if s.world_fingerprint != 0 && s.world_fingerprint != world_fingerprint(world) {
        return Some("the daemon runs another world than this bridge's --world: its frames would be wrong, none are published".into());
    }
    None
}

/// The daemon's iceoryx2 ports the bridge uses: its command service and status topic.
struct DaemonPorts {
    commands: CommandClient,
    statuses: TopicSubscriber<Status>,
}

impl DaemonPorts {
    fn open(instance: &str) -> Result<DaemonPorts, BridgeError> {
        let daemon_err = |e: &dyn std::fmt::Display| BridgeError::Daemon {
            instance: instance.to_string(),
            reason: e.to_string(),
        };
        let iox = IoxNode::open_named(instance, "armros2").map_err(|e| daemon_err(&e))?;
        Ok(DaemonPorts {
            commands: CommandClient::open(&iox).map_err(|e| daemon_err(&e))?,
            statuses: TopicSubscriber::<Status>::open(&iox).map_err(|e| daemon_err(&e))?,
        })
    }
}

/// The bridge's DDS topics and services.
struct RosPorts<'a> {
    joint_states: Publisher<JointState<'a>>,
    tf: Publisher<TfMessage<'a>>,
    tf_static: Publisher<TfMessage<'a>>,
    description: Publisher<StringMessage<'a>>,
    diagnostics: Publisher<DiagnosticArray<'a>>,
    goal_result: Publisher<StringMessage<'a>>,
    step_goals: Subscription<OwnedString>,
    walk_goals: Subscription<OwnedString>,
    stop_service: Server<TriggerRequest, TriggerResponse>,
    reset_service: Server<TriggerRequest, TriggerResponse>,
}

impl RosPorts<'_> {
    fn open<'a>(dds: &mut Dds, mapping: ServiceMapping) -> Result<RosPorts<'a>, BridgeError> {
        Ok(RosPorts {
            joint_states: dds.publisher(
                JOINT_STATES,
                type_name(&msg::JOINT_STATE),
                qos(Durability::Volatile, 10),
            )?,
            tf: dds.publisher(
                TF,
                type_name(&msg::TF_MESSAGE),
                qos(Durability::Volatile, 100),
            )?,
            tf_static: dds.publisher(
                TF_STATIC,
                type_name(&msg::TF_MESSAGE),
                qos(Durability::TransientLocal, 1),
            )?,
            description: dds.publisher(
                ROBOT_DESCRIPTION,
                type_name(&msg::STRING),
                qos(Durability::TransientLocal, 1),
            )?,
            diagnostics: dds.publisher(
                DIAGNOSTICS,
                MessageTypeName::new(DIAGNOSTIC_ARRAY.0, DIAGNOSTIC_ARRAY.1),
                qos(Durability::Volatile, 10),
            )?,
            goal_result: dds.publisher(
                GOAL_RESULT,
                type_name(&msg::STRING),
                qos(Durability::Volatile, 10),
            )?,
            step_goals: dds.subscription(STEP)?,
            walk_goals: dds.subscription(WALK)?,
            stop_service: dds.trigger(STOP, mapping)?,
            reset_service: dds.trigger(RESET, mapping)?,
        })
    }
}

/// Runs the bridge until `stop` is set.
pub fn run(options: &Options, stop: &AtomicBool) -> Result<(), BridgeError> {
    let instance = options.instance.as_str();
    let daemon = DaemonPorts::open(instance)?;
    let mut dds = Dds::start(options)?;
    let ros = RosPorts::open(&mut dds, options.service_mapping)?;
    let mut failures = 0u64;
    publish_setup(&ros, options, &mut failures);
    let mut follower = StatusFollower::new(options);
    while !stop.load(Ordering::Relaxed) {
        if let Ok(Some(s)) = daemon.statuses.latest() {
            follower.take(&s, &ros, &mut failures);
        }
        follower.publish_diagnostics(instance, &ros, &mut failures);
        serve_requests(&daemon.commands, instance, &ros, &mut failures);
        std::thread::sleep(POLL);
    }
    Ok(())
}

/// The arm's URDF and the station's frames, once: transient local, so late subscribers
/// get them from the writers' history.
fn publish_setup(ros: &RosPorts, options: &Options, failures: &mut u64) {
    let urdf = to_urdf(&options.model);
    send(&ros.description, StringMessage { data: &urdf }, failures);
    let station = frames::station_frames(&options.world);
    let station_tf = frames::stamped(&station, now());
    send(
        &ros.tf_static,
        TfMessage {
            transforms: &station_tf,
        },
        failures,
    );
}

/// What the bridge keeps of the daemon's statuses between two polls.
struct StatusFollower<'o> {
    options: &'o Options,
    arm_frames: ArmFrames,
    names: Vec<String>,
    started: Instant,
    /// The newest status with the time its tick last advanced.
    newest: Option<(Status, Instant)>,
    /// When any valid status last came.
    received: Instant,
    mismatch: Option<String>,
    last_outcome: Option<(u64, u8)>,
    last_diagnostics: Option<(Instant, u8)>,
}

impl<'o> StatusFollower<'o> {
    fn new(options: &'o Options) -> StatusFollower<'o> {
        StatusFollower {
            options,
            arm_frames: ArmFrames::new(&options.model),
            names: (1..=JOINTS).map(joint_name).collect(),
            started: Instant::now(),
            newest: None,
            received: Instant::now(),
            mismatch: None,
            last_outcome: None,
            last_diagnostics: None,
        }
    }

    /// A status read: when it is valid and its tick new, publishes the joint states, the
    /// arm's frames (unless the daemon runs another setup) and a goal's new outcome.
    fn take(&mut self, s: &Status, ros: &RosPorts, failures: &mut u64) {
        let valid = s.validate().is_ok();
        if valid {
            self.received = Instant::now();
        }
        if !valid || self.newest.map(|(n, _)| n.tick) == Some(s.tick) {
            return;
        }
        let (model, world) = (&self.options.model, &self.options.world);
        self.newest = Some((*s, Instant::now()));
        self.mismatch = setup_mismatch(s, model, world);
        let stamp = now();
        let header = Header {
            stamp,
            frame_id: "",
        };
        send(
            &ros.joint_states,
            JointState {
                header,
                name: &self.names,
                position: &s.q_measured,
                velocity: &[],
                effort: &[],
            },
            failures,
        );
        if self.mismatch.is_none() {
            if let Some(root) = live_root(s, model, world) {
                let transforms = self.arm_frames.transforms_at(&root, &s.q_measured, stamp);
                send(
                    &ros.tf,
                    TfMessage {
                        transforms: &transforms,
                    },
                    failures,
                );
            }
        }
        let outcome = (s.last_goal_id, s.last_outcome);
        if s.last_goal_id != 0
            && s.last_outcome != OutcomeCode::None as u8
            && self.last_outcome.is_some_and(|o| o != outcome)
        {
            let text = outcome_text(s);
            send(&ros.goal_result, StringMessage { data: &text }, failures);
        }
        self.last_outcome = Some(outcome);
    }

    /// `/diagnostics` for the daemon as last seen: every period, and at once when its
    /// level changes.
    fn publish_diagnostics(&mut self, instance: &str, ros: &RosPorts, failures: &mut u64) {
        let seen = match &self.newest {
            None => Seen::Never {
                waited_s: self.started.elapsed().as_secs_f64(),
            },
            Some((s, _)) if self.received.elapsed() > SILENCE => Seen::Silent {
                last: s,
                silent_s: self.received.elapsed().as_secs_f64(),
            },
            Some((s, at)) if at.elapsed() > SILENCE => Seen::Stalled {
                last: s,
                stalled_s: at.elapsed().as_secs_f64(),
            },
            Some((s, _)) => Seen::Live(s),
        };
        let entry = daemon_status(instance, seen, self.mismatch.as_deref());
        let due = self
            .last_diagnostics
            .is_none_or(|(at, level)| at.elapsed() >= DIAGNOSTICS_PERIOD || level != entry.level);
        if due {
            self.last_diagnostics = Some((Instant::now(), entry.level));
            publish_diagnostics(&ros.diagnostics, entry, failures);
        }
    }
}

/// The goals, stops and resets that came over DDS, each through the daemon's command
/// service; the goals' answers go to the goal-result topic.
fn serve_requests(commands: &CommandClient, instance: &str, ros: &RosPorts, failures: &mut u64) {
    for (subscription, walk) in [(&ros.step_goals, false), (&ros.walk_goals, true)] {
        while let Ok(Some((goal, _))) = subscription.take() {
            let text = run_goal(commands, instance, &goal.data, walk);
            send(&ros.goal_result, StringMessage { data: &text }, failures);
        }
    }
    for (server, command, what) in [
        (&ros.stop_service, Command::stop(), "stop"),
        (&ros.reset_service, Command::reset(), "reset"),
    ] {
        while let Ok(Some((id, _))) = server.receive_request() {
            let response = trigger(commands, instance, &command, what);
            let _ = server.send_response(id, response);
        }
    }
}

fn publish_diagnostics(
    publisher: &Publisher<DiagnosticArray<'_>>,
    entry: DiagnosticStatus,
    failures: &mut u64,
) {
    let status = [entry];
    send(
        publisher,
        DiagnosticArray {
            header: Header {
                stamp: now(),
                frame_id: "",
            },
            status: &status,
        },
        failures,
    );
}

/// DH frame 0 in the world from the status's stance, at the measured joints.
fn live_root(s: &Status, model: &ArmModel, world: &World) -> Option<inchworm_kinematics::Pose> {
    let support = if s.support_end == 0 {
        ArmEnd::End0
    } else {
        ArmEnd::End1
    };
    let base = usize::try_from(s.latched_base[support.index()]).ok()?;
    root_from_support(model, world, support, base, s.support_roll, &s.q_measured)
}

fn outcome_text(s: &Status) -> String {
    let outcome = OutcomeCode::describe(s.last_outcome);
    if s.last_reason.is_empty() {
        format!("goal {} {outcome}", s.last_goal_id)
    } else {
        format!(
            "goal {} {outcome}: {}",
            s.last_goal_id,
            s.last_reason.as_str()
        )
    }
}

fn call_error(instance: &str, e: CallError) -> String {
    match e {
        CallError::NoDaemon { .. } => format!(
            "no daemon answers on instance `{instance}`: start armd (and armsim) with --instance {instance}"
        ),
        other => other.to_string(),
    }
}

/// A step (one base) or walk (bases separated by spaces) goal through the
/// daemon's command service; the answer for `/inchworm/goal_result`.
fn run_goal(commands: &CommandClient, instance: &str, text: &str, walk: bool) -> String {
    let bases: Vec<&str> = text.split_whitespace().collect();
    let what = if walk {
        format!("walk {}", bases.join(" "))
    } else {
        format!("step to {}", text.trim())
    };
    let command = match (walk, bases.as_slice()) {
        (false, [base]) => Command::step(base),
        (false, _) => {
            return format!(
                "{what} refused: a step names one base, `{}` is not one",
                text.trim()
            )
        }
        (true, _) => Command::walk(&bases),
    };
    let command = match command {
        Ok(c) => c,
        Err(e) => return format!("{what} refused: {e}"),
    };
    match commands.call(&command, goal_call_timeout(bases.len(), 0.0)) {
        Ok(r) if r.is_accepted() => format!("goal {} accepted: {what}", r.goal_id),
        Ok(r) => format!("{what} rejected: {}", r.reason.as_str()),
        Err(e) => format!("{what} not sent: {}", call_error(instance, e)),
    }
}

fn trigger(
    commands: &CommandClient,
    instance: &str,
    command: &Command,
    what: &str,
) -> TriggerResponse {
    match commands.call(command, CALL_TIMEOUT) {
        Ok(r) if r.is_accepted() => TriggerResponse {
            success: true,
            message: if r.reason.is_empty() {
                format!("{what} sent")
            } else {
                format!("{what} sent: {}", r.reason.as_str())
            },
        },
        Ok(r) => TriggerResponse {
            success: false,
            message: format!("{what} refused: {}", r.reason.as_str()),
        },
        Err(e) => TriggerResponse {
            success: false,
            message: format!("{what} not sent: {}", call_error(instance, e)),
        },
    }
}
