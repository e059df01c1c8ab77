#!/usr/bin/env python3
"""Serializes a fixed sample of every pursuit_msgs message with rclpy and writes the CDR bytes.

The output JSON holds, per sample, the values (as JSON) and the bytes rclpy's rmw produced
(hex, with the 4-byte encapsulation header). msgs/tests/cdr_rclpy.rs reads the same values
into the Rust types, encodes them the way ros2-client does and compares byte for byte, so
the Rust serde structs and the rosidl-generated types agree on the wire.

Every message type of the package must have a hand-written sample here: a new .msg without
one fails this script (its default-valued sample alone would not exercise arrays or strings).

Usage: cdr_fixture.py [--output FILE]   (inside the virtualenv; run it in a network
namespace like everything else that loads the rmw: launch_scripts/netns.sh run ...)
"""

import argparse
import importlib.metadata
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402

# Values are chosen to exercise the layout: alignment after 1-byte fields, negative and
# extreme integers, empty and non-empty arrays, non-ASCII strings. Floats are exact binary
# fractions so that JSON, Python and Rust all hold the very same value (float32 included).
CELL_A = {"x": -7, "y": 2147483647}
CELL_B = {"x": 0, "y": -2147483648}
CELL_C = {"x": 12, "y": 3}

SIGHTING_A = {"id": 0, "cell": CELL_C, "difficulty": 4, "reward": 4.0, "priority": 0.3125}
SIGHTING_B = {"id": 5, "cell": CELL_A, "difficulty": 2, "reward": 2.0, "priority": 1234.5}

SAMPLES = {
    "GridCell": CELL_A,
    "AgentPose": {"id": 4294967295, "cell": CELL_B},
    "EvaderStatus": {
        "id": 2,
        "cell": CELL_C,
        "difficulty": 3,
        "captured": True,
        "captured_tick": 123456789012,
    },
    "WorldState": {
        "episode": 4294967295,
        "run_id": 305419896,
        "header": {"stamp": {"sec": -2147483648, "nanosec": 999999999}, "frame_id": "map"},
        "tick": 18446744073709551615,
        "width": 40,
        "height": 30,
        "pursuers": [{"id": 0, "cell": CELL_A}, {"id": 1, "cell": CELL_C}],
        "evaders": [
            {"id": 0, "cell": CELL_B, "difficulty": 4, "captured": False, "captured_tick": 0},
            {"id": 1, "cell": CELL_C, "difficulty": 2, "captured": True, "captured_tick": 77},
        ],
        "finished": True,
    },
    "Move": {"episode": 3, "run_id": 4294967295, "tick": 42, "role": 1, "agent_id": 7, "action": 4},
    "Hello": {"role": 2, "id": 11, "node_name": "pursuer_11"},
    "EvaderSighting": SIGHTING_A,
    "CoalitionInquiry": {"episode": 1, "run_id": 1, "round": 3, "tick": 120, "evaders": [SIGHTING_A, SIGHTING_B]},
    "InquiryResponse": {
        "episode": 1,
        "run_id": 2,
        "round": 3,
        "pursuer_id": 9,
        "cell": CELL_C,
        "confidence": 0.75,
        "credit": -1.5,
        "pursuit_range": 12.0,
    },
    "Coalition": {"group_id": 1, "evader_ids": [0, 2], "pursuer_ids": [1, 4, 5, 4294967295]},
    "CoalitionAssignment": {
        "episode": 7,
        "run_id": 3,
        "round": 4,
        "tick": 200,
        "expires_tick": 260,
        "flexibility": 2,
        "flexibility_retargets": 4294967295,
        "coalitions": [
            {"group_id": 0, "evader_ids": [1], "pursuer_ids": []},
            {"group_id": 1, "evader_ids": [0, 3], "pursuer_ids": [2, 7, 8]},
        ],
    },
    "PayoffMap": {
        "episode": 7,
        "run_id": 4,
        "round": 4,
        "group_id": 1,
        "pursuer_ids": [2, 7, 8],
        "map_origin_x": -5,
        "map_origin_y": 1,
        "map_width": 9,
        "map_height": 6,
        "part": 2,
        "parts": 3,
        "origin_x": -2,
        "origin_y": 3,
        "width": 3,
        "height": 2,
        "values": [0.5, -1.25, 0.0, 3.0, 0.125, 100.0],
    },
    "RejectionCount": {"reason": "of another run", "publisher": "01" * 16, "count": 18446744073709551615},
    "RejectionCounts": {
        "episode": 2,
        "run_id": 7,
        "total": 10001,
        "counts": [
            {"reason": "of another run", "publisher": "01" * 16, "count": 1},
            {"reason": "not from the role's bound participant", "publisher": "ff" * 16, "count": 10000},
        ],
    },
    "PursuerOutcome": {"pursuer_id": 8, "participated": True, "rewards": 2, "punishments": 1},
    "CoalitionOutcome": {
        "episode": 7,
        "run_id": 5,
        "round": 4,
        "tick": 260,
        "outcomes": [
            {"pursuer_id": 2, "participated": True, "rewards": 1, "punishments": 0},
            {"pursuer_id": 3, "participated": False, "rewards": 0, "punishments": 0},
        ],
    },
    "EpisodeResult": {
        "episode": 199,
        "run_id": 6,
        "case_name": "case 1 — grouped évaders",
        "seed": 2024,
        "iterations": 311,
        "captured_all": True,
        "evaders_captured": 4,
        "flexibility": 6,
        "flexibility_retargets": 5,
        "trajectory_hash": "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08",
        "missed_moves": 0,
        "rounds": 17,
    },
}


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--output", default="-", help="fixture file (default stdout)")
    args = p.parse_args(argv)

    from rclpy.serialization import deserialize_message, serialize_message

    classes = pursuit_ros.package_message_classes()
    missing = sorted(set(classes) - set(SAMPLES))
    unknown = sorted(set(SAMPLES) - set(classes))
    if missing or unknown:
        pursuit_ros.fail(f"samples out of date: no sample for {missing}, no message type for {unknown}", 1)

    samples = []
    for name in sorted(classes):
        cls = classes[name]
        for label, value in (("sample", SAMPLES[name]), ("default", pursuit_ros.to_jsonable(cls()))):
            msg = pursuit_ros.from_jsonable(cls, value)
            # The message must hold exactly the sample (no float32 rounding, no clamping),
            # or the Rust side would be encoding different values.
            if pursuit_ros.to_jsonable(msg) != value:
                pursuit_ros.fail(f"{name}/{label}: value changed when stored in the message", 1)
            data = serialize_message(msg)
            if deserialize_message(data, cls) != msg:
                pursuit_ros.fail(f"{name}/{label}: rclpy does not round-trip its own bytes", 1)
            samples.append(
                {
                    "name": name,
                    "label": label,
                    "ros_type": f"{pursuit_ros.PACKAGE}/msg/{name}",
                    "value": value,
                    "cdr_hex": data.hex(),
                }
            )

    from rclpy.utilities import get_rmw_implementation_identifier

    fixture = {
        "format": 1,
        "generator": "tests/ros/cdr_fixture.py",
        "rclpy_version": importlib.metadata.version("ros-rclpy"),
        "rmw_implementation": get_rmw_implementation_identifier(),
        "samples": samples,
    }
    text = json.dumps(fixture, indent=1, ensure_ascii=False)
    if args.output == "-":
        print(text)
    else:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text + "\n")
        print(f"cdr_fixture: wrote {len(samples)} samples to {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
