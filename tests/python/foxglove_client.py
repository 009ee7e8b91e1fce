"""A Foxglove WebSocket protocol client the project did not write: PyPI's
`websockets` speaking the protocol (subprotocol `foxglove.sdk.v1`, the name
the `foxglove` crate's server negotiates; the same protocol as
`foxglove.websocket.v1`), and PyPI's `rosbags` decoding the CDR messages from
the `.msg` schemas the server advertises.

It reads the server's advertisement, subscribes to /joint_states and
/inchworm/status (and the statics, which are sent once per subscriber), and
decodes COUNT joint states: each one's positions, its log time, and, when a
status came with the same log time (the same daemon status), that status's
tick. Prints one JSON object on stdout:

  {"channels": {topic: {"encoding", "schemaName"}}, "joint_states": [
   {"log_time", "position", "names", "tick"}], "statics": [topics received]}

Usage: python foxglove_client.py URL COUNT [TIMEOUT_S] [--all]. Exits 1 naming
what failed. With --all (a load for tools/foxglove_load.py) it subscribes to
every channel, reads until COUNT joint states or TIMEOUT_S, and prints only the
number of messages it took.
"""
import json
import struct
import sys
import time

from rosbags.typesys import Stores, get_typestore
from websockets.sync.client import connect

from ros2_schema import SchemaError, register_schema

SUBPROTOCOL = "foxglove.sdk.v1"
STATICS = ["/robot_description", "/tf_static", "/scene"]


def fail(message):
    print(f"foxglove_client: {message}", file=sys.stderr)
    sys.exit(1)


def main():
    if len(sys.argv) < 3:
        fail("usage: foxglove_client.py URL COUNT [TIMEOUT_S]")
    load = "--all" in sys.argv
    args = [a for a in sys.argv[1:] if a != "--all"]
    url, count = args[0], int(args[1])
    deadline = time.monotonic() + (float(args[2]) if len(args) > 2 else 30.0)
    taken = 0
    typestore = get_typestore(Stores.EMPTY)
    channels = {}
    by_id = {}
    subscribed = {}
    states = []
    ticks = {}
    statics = set()
    with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None) as ws:
        if ws.subprotocol != SUBPROTOCOL:
            fail(f"the server chose the subprotocol {ws.subprotocol!r}")
        while len(states) < count:
            left = deadline - time.monotonic()
            if left <= 0 and load:
                print(json.dumps({"messages": taken, "joint_states": len(states)}))
                return
            if left <= 0:
                fail(f"{len(states)} of {count} joint states within the time limit; channels {sorted(channels)}")
            try:
                message = ws.recv(timeout=left)
            except TimeoutError:
                continue
            taken += 1
            if isinstance(message, str):
                op = json.loads(message)
                if op.get("op") != "advertise":
                    continue
                for channel in op["channels"]:
                    channels[channel["topic"]] = {
                        "encoding": channel["encoding"],
                        "schemaName": channel["schemaName"],
                    }
                    by_id[channel["id"]] = channel
                wanted = [c for c in op["channels"] if load
                          or c["topic"] in ["/joint_states", "/inchworm/status"] + STATICS]
                for channel in wanted:
                    if channel["encoding"] == "cdr":
                        try:
                            register_schema(typestore, channel["schemaName"], channel["schema"])
                        except SchemaError as e:
                            fail(str(e))
                    sub = len(subscribed) + 1
                    subscribed[sub] = channel
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": sub, "channelId": c["id"]} for sub, c in subscribed.items()
                    if c in wanted]}))
                continue
            if message[0] != 0x01:
                continue  # not message data (time, or another binary op)
            sub, log_time = struct.unpack_from("<IQ", message, 1)
            payload = message[13:]
            channel = subscribed.get(sub)
            if channel is None:
                fail(f"message data for subscription {sub}, which was never made")
            topic = channel["topic"]
            if load and topic != "/joint_states":
                continue
            if topic in STATICS:
                statics.add(topic)
                if channel["encoding"] == "cdr":
                    typestore.deserialize_cdr(payload, channel["schemaName"])
                else:
                    json.loads(payload)
            elif topic == "/inchworm/status":
                ticks[log_time] = json.loads(payload)["tick"]
            elif topic == "/joint_states":
                msg = typestore.deserialize_cdr(payload, channel["schemaName"])
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                if stamp != log_time:
                    fail(f"a joint state stamped {stamp} logged at {log_time}")
                states.append({
                    "log_time": log_time,
                    "names": list(msg.name),
                    "position": [float(v) for v in msg.position],
                })
        # The status of a tick is sent after its joint states: a little longer for the last ones.
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            try:
                message = ws.recv(timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(message, bytes) and message[0] == 0x01:
                sub, log_time = struct.unpack_from("<IQ", message, 1)
                channel = subscribed.get(sub)
                if channel is not None and channel["topic"] == "/inchworm/status":
                    ticks[log_time] = json.loads(message[13:])["tick"]
    for state in states:
        state["tick"] = ticks.get(state["log_time"])
    print(json.dumps({"channels": channels, "joint_states": states, "statics": sorted(statics)}))


if __name__ == "__main__":
    main()
