"""A ROS 2 peer the project did not write: Eclipse Cyclone DDS (PyPI's
`cyclonedds`) with the stock ROS 2 message types declared here as IdlStruct
(the field lists of sensor_msgs, tf2_msgs, std_msgs, diagnostic_msgs and
std_srvs; their DDS names as ROS 2 writes them). Run by
tests/tests/ros2_bridge.rs against armros2 on the same host:

  ros2_peer.py --domain D --step BASE

It takes the bridge's transient-local /robot_description and /tf_static,
sends a step goal on /inchworm/step, follows /joint_states and /tf while the
arm moves, sends a stop over the std_srvs/srv/Trigger service
/inchworm/stop (the request and reply topics of ROS 2's service mapping)
once the joints have moved, waits until they hold still, and prints one JSON
object with what it saw. Every check of its own fails it with exit 1.
Discovery stays on 127.0.0.1 (CYCLONEDDS_URI below: loopback, no multicast,
unicast peer 127.0.0.1).
"""
import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field

os.environ["CYCLONEDDS_URI"] = (
    "<CycloneDDS><Domain id='any'><General>"
    "<Interfaces><NetworkInterface address='127.0.0.1'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
    "</Domain></CycloneDDS>"
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint32, uint8  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402
from tf_chain import compose  # noqa: E402


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header
    status: sequence[DiagnosticStatus]


@dataclass
class TriggerRequest(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    structure_needs_at_least_one_field: uint8


@dataclass
class TriggerResponse(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    success: bool
    message: str


def fail(what, seen):
    print(json.dumps({"error": what, **seen}))
    sys.exit(1)


def chain_to(message, target):
    """The target frame's position in `world`, composing the message's
    transforms parent to child (each must name the previous child as parent)."""
    by_child = {t.child_frame_id: t for t in message.transforms}
    path = []
    frame = target
    while frame != "world":
        if frame not in by_child:
            return None
        path.append(by_child[frame])
        frame = by_child[frame].header.frame_id
    return compose(reversed(path))


def expect_gone(dp, limit):
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    diagnostics = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=qos)
    start = time.monotonic()
    seen = []
    live = False
    while time.monotonic() - start < limit:
        for m in diagnostics.take(N=10):
            for st in m.status:
                entry = {"level": int(st.level), "name": st.name, "message": st.message}
                seen.append(entry)
                if st.level == 0 and not live:
                    # The bridge sees the daemon: the test may stop it now.
                    live = True
                    print("live", flush=True)
                if live and st.level == 2 and "is gone" in st.message:
                    print(json.dumps({"gone": entry}))
                    return
        time.sleep(0.01)
    fail("diagnostics never said the daemon is gone", {"diagnostics": seen[-5:]})


def send_step(dp, base, limit):
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    results = DataReader(dp, Topic(dp, "rt/inchworm/goal_result", String), qos=qos)
    step = DataWriter(dp, Topic(dp, "rt/inchworm/step", String), qos=qos)
    start = time.monotonic()
    sent = False
    seen = []
    while time.monotonic() - start < limit:
        if not sent and step.get_matched_subscriptions() and results.get_matched_publications():
            step.write(String(data=base))
            sent = True
        for m in results.take(N=10):
            seen.append(m.data)
            if m.data.endswith(" accepted: step to " + base):
                print(json.dumps({"accepted": m.data}))
                return
        time.sleep(0.01)
    fail("the step was not accepted", {"goal_results": seen, "sent": sent})


def listen(dp, seconds):
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100))
    joints = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=qos)
    tf = DataReader(dp, Topic(dp, "rt/tf", TFMessage), qos=qos)
    counts = {"joint_states": 0, "tf": 0}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        counts["joint_states"] += len(joints.take(N=100))
        counts["tf"] += len(tf.take(N=100))
        time.sleep(0.01)
    print(json.dumps(counts))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--step", help="the base of the step goal to send and stop")
    parser.add_argument("--send-step", help="only send a step to this base and wait for its acceptance")
    parser.add_argument("--listen", type=float, help="only count /joint_states and /tf for this many seconds")
    parser.add_argument("--expect-gone", action="store_true", help="only wait for /diagnostics to say the daemon is live (prints `live`), then gone")
    parser.add_argument("--move", type=float, default=0.05, help="rad the joints must move before the stop")
    parser.add_argument("--limit", type=float, default=120.0)
    args = parser.parse_args()

    dp = DomainParticipant(args.domain)
    if args.send_step:
        send_step(dp, args.send_step, args.limit)
        return
    if args.listen:
        listen(dp, args.listen)
        return
    if args.expect_gone:
        expect_gone(dp, args.limit)
        return
    if not args.step:
        parser.error("--step or --expect-gone")
    reliable = Policy.Reliability.Reliable(duration(seconds=1))
    volatile = Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(100))
    latched = Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))

    def reader(name, kind, qos=volatile):
        return DataReader(dp, Topic(dp, name, kind), qos=qos)

    joints = reader("rt/joint_states", JointState)
    tf = reader("rt/tf", TFMessage)
    tf_static = reader("rt/tf_static", TFMessage, latched)
    description = reader("rt/robot_description", String, latched)
    diagnostics = reader("rt/diagnostics", DiagnosticArray)
    results = reader("rt/inchworm/goal_result", String)
    stop_replies = reader("rr/inchworm/stopReply", TriggerResponse)
    step = DataWriter(dp, Topic(dp, "rt/inchworm/step", String), qos=volatile)
    stop = DataWriter(dp, Topic(dp, "rq/inchworm/stopRequest", TriggerRequest), qos=volatile)

    seen = {
        "joint_states": 0,
        "tf": 0,
        "goal_results": [],
        "diagnostics": [],
        "tf_static_frames": [],
        "robot_description_bytes": 0,
        "stop_reply": None,
    }
    start = time.monotonic()
    first = last = None
    last_tf = None
    last_change = time.monotonic()
    stop_sent = False
    step_sent = False
    moved = 0.0

    def elapsed():
        return time.monotonic() - start

    while True:
        if elapsed() > args.limit:
            fail("time limit", seen)
        for s in joints.take(N=100):
            seen["joint_states"] += 1
            if list(s.name) != [f"joint_{i}" for i in range(1, 8)] or len(s.position) != 7:
                fail(f"joint state names or positions: {s.name} {s.position}", seen)
            if first is None:
                first = list(s.position)
            if last is not None and max(abs(a - b) for a, b in zip(last, s.position)) > 1e-9:
                last_change = time.monotonic()
            last = list(s.position)
            moved = max(moved, max(abs(a - b) for a, b in zip(first, last)))
        for m in tf.take(N=100):
            seen["tf"] += 1
            last_tf = m
        for m in tf_static.take(N=10):
            seen["tf_static_frames"] = sorted(t.child_frame_id for t in m.transforms)
        for m in description.take(N=10):
            seen["robot_description_bytes"] = len(m.data)
        for m in diagnostics.take(N=100):
            for st in m.status:
                entry = {"level": int(st.level), "name": st.name, "message": st.message}
                if not seen["diagnostics"] or seen["diagnostics"][-1] != entry:
                    seen["diagnostics"].append(entry)
        for m in results.take(N=10):
            seen["goal_results"].append(m.data)
        for m in stop_replies.take(N=10):
            seen["stop_reply"] = {"success": bool(m.success), "message": m.message}

        ready = first is not None and seen["robot_description_bytes"] > 0 and seen["tf_static_frames"]
        if ready and not step_sent and step.get_matched_subscriptions():
            step.write(String(data=args.step))
            step_sent = True
            seen["step_sent_s"] = round(elapsed(), 3)
        if step_sent and not stop_sent and moved > args.move and stop.get_matched_subscriptions():
            stop.write(TriggerRequest(structure_needs_at_least_one_field=0))
            stop_sent = True
            seen["stop_sent_s"] = round(elapsed(), 3)
            seen["moved_at_stop_rad"] = moved
        aborted = any(" aborted" in r for r in seen["goal_results"])
        if stop_sent and aborted and seen["stop_reply"] and time.monotonic() - last_change > 1.0:
            break
        time.sleep(0.005)

    if last_tf is None:
        fail("no /tf message", seen)
    end1 = chain_to(last_tf, "end1")
    if end1 is None:
        fail("the /tf chain does not reach end1 from world", seen)
    seen["final_position"] = last
    seen["end1_world"] = end1
    seen["moved_rad"] = moved
    seen["tf_frames"] = [t.child_frame_id for t in last_tf.transforms]
    print(json.dumps(seen))


if __name__ == "__main__":
    main()
