"""Reads a run folder's run.mcap with readers the project did not write and
checks it against the folder's telemetry.csv:

- the file's summary, chunks (compressed) and every message, through PyPI's
  `mcap`; every CDR message decoded by `mcap-ros2-support` from the schema the
  file carries, and again by `rosbags` (its own CDR reader, with the types
  registered from the same `.msg` text); every JSON message parsed;
- /joint_states, one per CSV row in order: the positions and velocities are
  the CSV's (as the CSV writes them, 9 decimals), /joint_commands the setpoints;
- /tf: the chain world -> end0 -> ... -> end1 composed as quaternions and
  vectors gives the far end the telemetry records at that tick within 1e-6 m;
- /robot_description is a URDF naming every frame /tf carries; /tf_static
  holds every base; the scene has boxes; the attachments are there.

Usage: python check_mcap.py RUN_FOLDER [--expect-goals]. Prints one line of
counts on success; exits 1 naming the first check that failed.
"""
import csv
import glob
import json
import math
import os
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from tf_chain import compose


def fail(message):
    print(f"check_mcap: {message}", file=sys.stderr)
    sys.exit(1)


def rows_of(folder):
    rotated = sorted(
        glob.glob(os.path.join(folder, "telemetry.*.csv")),
        key=lambda p: -int(os.path.basename(p).split(".")[1]),
    )
    rows = []
    for path in rotated + [os.path.join(folder, "telemetry.csv")]:
        with open(path, newline="") as f:
            rows.extend(csv.DictReader(f))
    return rows


def register_schema(typestore, name, text):
    """The file's own .msg text, split at its separator lines, as rosbags types."""
    parts = text.split("=" * 80 + "\n")
    types = {}
    types.update(get_types_from_msg(parts[0], name))
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        if not header.startswith("MSG: "):
            fail(f"schema {name}: a nested part starts {header!r}")
        nested = header[5:]
        if "/msg/" not in nested:
            pkg, _, msg = nested.partition("/")
            nested = f"{pkg}/msg/{msg}"
        types.update(get_types_from_msg(body, nested))
    typestore.register(types)


def main():
    folder = sys.argv[1]
    expect_goals = "--expect-goals" in sys.argv
    path = os.path.join(folder, "run.mcap")
    rows = rows_of(folder)
    if not rows:
        fail("telemetry.csv has no rows")

    factory = DecoderFactory()
    typestore = get_typestore(Stores.EMPTY)
    registered = set()
    decoders = {}
    by_topic = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes:
            fail("no summary or no chunks")
        compressions = {c.compression for c in summary.chunk_indexes}
        if compressions != {"zstd"}:
            fail(f"chunk compression {compressions}, not zstd")
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            if channel.message_encoding == "cdr":
                if schema.encoding != "ros2msg":
                    fail(f"{topic}: schema encoding {schema.encoding}")
                if schema.id not in decoders:
                    decoders[schema.id] = factory.decoder_for("cdr", schema)
                first = decoders[schema.id](message.data)
                if schema.name not in registered:
                    register_schema(typestore, schema.name, schema.data.decode())
                    registered.add(schema.name)
                second = typestore.deserialize_cdr(message.data, schema.name)
                decoded = (first, second)
            elif channel.message_encoding == "json":
                if schema.encoding != "jsonschema":
                    fail(f"{topic}: schema encoding {schema.encoding}")
                json.loads(schema.data)
                decoded = json.loads(message.data)
            else:
                fail(f"{topic}: message encoding {channel.message_encoding}")
            by_topic.setdefault(topic, []).append((message.log_time, decoded))
        attachments = {a.name: a for a in reader.iter_attachments()}

    for topic in ["/joint_states", "/joint_commands", "/tf", "/tf_static",
                  "/robot_description", "/inchworm/status", "/scene"]:
        if topic not in by_topic:
            fail(f"no message on {topic}")

    # Joint states: one per row, in order, equal to the CSV as it writes them.
    states = by_topic["/joint_states"]
    commands = by_topic["/joint_commands"]
    if len(states) != len(rows) or len(commands) != len(rows):
        fail(f"{len(states)} joint states, {len(commands)} commands for {len(rows)} rows")
    stamp_to_row = {}
    for i, (row, (_, (a, b)), (_, (c, _))) in enumerate(zip(rows, states, commands)):
        for j in range(7):
            for value, column in ((a.position[j], f"q_meas_{j+1}"),
                                  (b.position[j], f"q_meas_{j+1}"),
                                  (c.position[j], f"q_set_{j+1}")):
                if f"{value:.9f}" != row[column]:
                    fail(f"row {i + 2} {column}: {value:.9f} in the recording, {row[column]} in the CSV")
        if "q_vel_1" in row:
            for j in range(7):
                if f"{a.velocity[j]:.9f}" != row[f"q_vel_{j+1}"]:
                    fail(f"row {i + 2} q_vel_{j+1}: {a.velocity[j]:.9f} in the recording, {row[f'q_vel_{j+1}']} in the CSV")
        if list(a.name) != [f"joint_{j}" for j in range(1, 8)]:
            fail(f"joint names {a.name}")
        stamp = (a.header.stamp.sec, a.header.stamp.nanosec)
        if stamp != (b.header.stamp.sec, b.header.stamp.nanosec):
            fail("the two readers disagree on a stamp")
        stamp_to_row[stamp] = row

    # The tf chain to the far end.
    worst = 0.0
    tf_count = 0
    for _, (msg, other) in by_topic["/tf"]:
        if len(msg.transforms) != len(other.transforms):
            fail("the two readers disagree on a /tf message")
        frames = [t.header.frame_id for t in msg.transforms]
        children = [t.child_frame_id for t in msg.transforms]
        if frames[0] != "world" or children[-1] != "end1" or frames[1:] != children[:-1]:
            fail(f"/tf is not the chain world -> end1: {frames} -> {children}")
        stamp = (msg.transforms[0].header.stamp.sec, msg.transforms[0].header.stamp.nanosec)
        row = stamp_to_row.get(stamp)
        if row is None:
            fail(f"/tf stamped {stamp}: no joint state has that stamp")
        p = compose(msg.transforms)
        recorded = [float(row[f"end1_{a}"]) for a in "xyz"]
        gap = math.dist(p, recorded)
        worst = max(worst, gap)
        if gap > 1e-6:
            fail(f"tick {row['tick']}: /tf puts end1 at {p}, telemetry at {recorded} ({gap:.3g} m)")
        tf_count += 1

    (_, (description, _)), = by_topic["/robot_description"]
    urdf = description.data
    if "<robot" not in urdf:
        fail("/robot_description is no URDF")
    for name in children:
        if f'<link name="{name}"' not in urdf:
            fail(f"the URDF has no link {name}")
    (_, (static, _)), = by_topic["/tf_static"]
    bases = [t.child_frame_id for t in static.transforms if t.child_frame_id.startswith("base_")]
    if not bases:
        fail("/tf_static has no base")
    (_, scene), = by_topic["/scene"]
    if not scene["entities"] or not all(e["cubes"] for e in scene["entities"]):
        fail("the scene has no boxes")
    if expect_goals and not by_topic.get("/inchworm/goals"):
        fail("no goal on /inchworm/goals")
    for name in ["arm.toml", "world.toml", "summary.json"]:
        if name not in attachments:
            fail(f"no attachment {name}: {sorted(attachments)}")
    if not any(n.endswith(".hgrm") for n in attachments):
        fail(f"no histogram attached: {sorted(attachments)}")

    messages = sum(len(v) for v in by_topic.values())
    print(
        f"check_mcap: {messages} messages decoded on {len(by_topic)} topics "
        f"({len(registered)} CDR types by both readers), {len(rows)} joint states equal to the CSV, "
        f"{tf_count} /tf chains within {worst:.2e} m of end1, "
        f"{len(by_topic.get('/inchworm/events', []))} events, "
        f"{len(by_topic.get('/inchworm/goals', []))} goal notes, {len(attachments)} attachments"
    )


if __name__ == "__main__":
    main()
