#!/usr/bin/env python3
"""Opens a recorded bag with two independent readers and checks that they agree.

- rosbags' AnyReader with an EMPTY type store: every message must decode from the message
  definitions the bag itself carries (no type registered beforehand, nothing from a ROS
  install), as `ros2 bag play` without the package or Foxglove would have to.
- the `mcap` reader: header profile `ros2`, summary with statistics, chunk indexes, the
  `rosbag2` metadata record, `ros2msg` schemas and `cdr` channels with their QoS metadata.

Both must count the same messages per topic, and so must the bag's metadata.yaml.

Prints one JSON object on stdout: per topic the count, the distinct WorldState ticks, the
result (EpisodeResult fields), whether each finished state was seen, the visualizer's marker
namespaces and each grid topic's last size and frame (when recorded), and the mcap summary's
totals. Exit status 1 with one line on stderr on any disagreement, 2 for bad arguments.

Usage: check_bag.py BAG_DIR     (inside the virtualenv of launch_scripts/setup_ros_env.sh)
"""

import json
import sys
from pathlib import Path


def fail(message, code=1):
    print(f"check_bag.py: {message}", file=sys.stderr)
    sys.exit(code)


def plain(value):
    """A decoded rosbags message as JSON-ready values."""
    if hasattr(value, "__dataclass_fields__"):
        return {k: plain(getattr(value, k)) for k in value.__dataclass_fields__ if k != "__msgtype__"}
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def main(argv):
    if len(argv) != 1:
        fail("usage: check_bag.py BAG_DIR", 2)
    bag = Path(argv[0])
    if not (bag / "metadata.yaml").is_file():
        fail(f"{bag} is not a bag directory (no metadata.yaml)", 2)

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts = {}
    ticks = set()
    finished = False
    results = []
    marker_namespaces = set()
    grids = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.msgtype == "pursuit_msgs/msg/WorldState":
                ticks.add(msg.tick)
                finished = finished or msg.finished
            elif conn.msgtype == "pursuit_msgs/msg/EpisodeResult":
                results.append(plain(msg))
            elif conn.msgtype == "visualization_msgs/msg/MarkerArray":
                marker_namespaces.update(m.ns for m in msg.markers)
            elif conn.msgtype == "nav_msgs/msg/OccupancyGrid":
                # The latest grid of each topic: its size and frame.
                grids[conn.topic] = [msg.info.width, msg.info.height, msg.header.frame_id]
        rosbags_total = reader.message_count

    from mcap.reader import make_reader

    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        fail(f"{bag} holds {len(files)} .mcap files, not one")
    with open(files[0], "rb") as f:
        r = make_reader(f)
        header = r.get_header()
        if header.profile != "ros2":
            fail(f"MCAP profile {header.profile!r}, not 'ros2'")
        summary = r.get_summary()
        if summary is None or summary.statistics is None:
            fail("the MCAP file has no summary with statistics")
        stats = summary.statistics
        if not summary.chunk_indexes:
            fail("the MCAP file has no chunk indexes")
        mcap_counts = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or schema.encoding != "ros2msg" or ch.message_encoding != "cdr":
                fail(f"{ch.topic}: not a cdr channel with a ros2msg schema")
            if schema.name != types.get(ch.topic):
                fail(f"{ch.topic}: schema {schema.name} but rosbags read {types.get(ch.topic)}")
            for key in ("offered_qos_profiles", "topic_type_hash"):
                if key not in ch.metadata:
                    fail(f"{ch.topic}: channel metadata has no {key}")
            n = stats.channel_message_counts.get(cid, 0)
            if n:
                mcap_counts[ch.topic] = mcap_counts.get(ch.topic, 0) + n
        records = {m.name: m.metadata for m in r.iter_metadata()}
        if "serialized_metadata" not in records.get("rosbag2", {}):
            fail("no rosbag2 metadata record with serialized_metadata")
        # Reading every message through the summary's indexes, too.
        indexed = sum(1 for _ in r.iter_messages())

    if mcap_counts != counts:
        fail(f"per-topic counts differ: mcap {mcap_counts}, rosbags {counts}")
    if not (stats.message_count == rosbags_total == sum(counts.values()) == indexed):
        fail(
            f"totals differ: mcap statistics {stats.message_count}, indexed {indexed}, "
            f"rosbags {rosbags_total}, decoded {sum(counts.values())}"
        )

    # metadata.yaml, read with the YAML parser rosbags itself uses.
    from ruamel.yaml import YAML

    info = YAML(typ="safe").load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {
        t["topic_metadata"]["name"]: t["message_count"]
        for t in info["topics_with_message_count"]
        if t["message_count"]
    }
    if listed != counts or info["message_count"] != sum(counts.values()):
        fail(f"metadata.yaml counts {listed} (total {info['message_count']}) differ from the messages {counts}")
    if info["version"] != 9 or info["storage_identifier"] != "mcap":
        fail(f"metadata.yaml: version {info['version']}, storage {info['storage_identifier']}")

    print(
        json.dumps(
            {
                "counts": counts,
                "ticks": sorted(ticks),
                "finished": finished,
                "results": results,
                "marker_namespaces": sorted(marker_namespaces),
                "grids": grids,
                "mcap": {
                    "message_count": stats.message_count,
                    "channels": len(summary.channels),
                    "chunks": len(summary.chunk_indexes),
                    "metadata_records": sorted(records),
                },
            },
            sort_keys=True,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
