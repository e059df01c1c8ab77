#!/usr/bin/env python3
"""Serializes a fixed sample of every standard message type of ros_std_msgs and writes the CDR
bytes, the field lists and the RIHS01 type hashes of the installed definitions.

For each type the output JSON holds the sample's values, the bytes (hex, with the 4-byte
encapsulation header), the fields as the definition declares them (`name`, `type`, arrays
as `T[]`, nested types as `pkg/Type`) and the type hash. Bytes come from rclpy (rosidl type
support + rmw_fastrtps); tf2_msgs has no wheel, so TFMessage's bytes come from rosbags' CDR
codec and its definition from rosbags' Kilted type store. Hashes come from the .json type
descriptions the wheels ship and, for TFMessage, from rosbags' RIHS01.

ros_std_msgs/tests/cdr_rclpy.rs reads it (path in PURSUIT_STD_CDR_FIXTURE) and compares the
Rust types byte for byte, field list for field list, and hash for hash.

Usage: std_cdr_fixture.py [--output FILE]   (inside the virtualenv and a network namespace:
launch_scripts/netns.sh run -- ...; nothing here opens a socket, but the rmw is loaded)
"""

import argparse
import importlib
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402

# Exact binary fractions only, so JSON, Python and Rust hold the very same value (float32 too).
TIME = {"sec": -5, "nanosec": 999999999}
DURATION = {"sec": 3, "nanosec": 500000000}
HEADER = {"stamp": TIME, "frame_id": "map — ü"}
COLOR = {"r": 1.0, "g": 0.5, "b": 0.25, "a": 0.125}
POINT = {"x": 1.5, "y": -2.25, "z": 1e100}
VECTOR = {"x": 0.0, "y": 0.5, "z": -0.0}
QUAT = {"x": 0.0, "y": 0.0, "z": 0.7071067811865476, "w": 0.7071067811865476}
POSE = {"position": POINT, "orientation": QUAT}
TRANSFORM = {"translation": VECTOR, "rotation": QUAT}
TRANSFORM_STAMPED = {"header": HEADER, "child_frame_id": "world", "transform": TRANSFORM}
IMAGE = {"header": HEADER, "format": "png", "data": [0, 1, 2, 255]}
UV = {"u": 0.25, "v": 0.75}
MESH = {"filename": "a.stl", "data": [7, 8, 9]}
MARKER = {
    "header": HEADER,
    "ns": "pursuers",
    "id": -3,
    "type": 6,
    "action": 0,
    "pose": POSE,
    "scale": {"x": 0.75, "y": 0.75, "z": 0.5},
    "color": COLOR,
    "lifetime": DURATION,
    "frame_locked": True,
    "points": [POINT, {"x": 0.0, "y": 1.0, "z": 2.0}],
    "colors": [COLOR],
    "texture_resource": "",
    "texture": IMAGE,
    "uv_coordinates": [UV, UV],
    "text": "e3 (4)",
    "mesh_resource": "package://x/y.dae",
    "mesh_file": MESH,
    "mesh_use_embedded_materials": True,
}
META = {"map_load_time": TIME, "resolution": 1.0, "width": 3, "height": 2, "origin": POSE}

SAMPLES = {
    "builtin_interfaces/msg/Time": TIME,
    "builtin_interfaces/msg/Duration": DURATION,
    "std_msgs/msg/Header": HEADER,
    "std_msgs/msg/ColorRGBA": COLOR,
    "geometry_msgs/msg/Point": POINT,
    "geometry_msgs/msg/Vector3": VECTOR,
    "geometry_msgs/msg/Quaternion": QUAT,
    "geometry_msgs/msg/Pose": POSE,
    "geometry_msgs/msg/Transform": TRANSFORM,
    "geometry_msgs/msg/TransformStamped": TRANSFORM_STAMPED,
    "sensor_msgs/msg/CompressedImage": IMAGE,
    "visualization_msgs/msg/UVCoordinate": UV,
    "visualization_msgs/msg/MeshFile": MESH,
    "visualization_msgs/msg/Marker": MARKER,
    "visualization_msgs/msg/MarkerArray": {"markers": [MARKER, MARKER]},
    "nav_msgs/msg/MapMetaData": META,
    "nav_msgs/msg/OccupancyGrid": {"header": HEADER, "info": META, "data": [-1, 0, 100, 50, -128, 127]},
    "tf2_msgs/msg/TFMessage": {"transforms": [TRANSFORM_STAMPED, TRANSFORM_STAMPED]},
    "rosgraph_msgs/msg/Clock": {"clock": TIME},
}
# Types without a wheel: checked through rosbags instead of rclpy.
NO_WHEEL = {"tf2_msgs/msg/TFMessage"}

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}


def fields_of_msg_text(package, text):
    """(name, type) per field of a .msg text: constants and comments dropped, nested types
    named pkg/Type (a bare name is of the same package), arrays as T[]."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        ftype, rest = parts[0], " ".join(parts[1:])
        if "=" in rest.split()[0] or (len(parts) > 1 and "=" in parts[1]):
            continue  # a constant: TYPE NAME=VALUE
        name = rest.split()[0]
        array = ftype.endswith("[]")
        base = ftype[:-2] if array else ftype
        if re.search(r"[\[<]", base):
            pursuit_ros.fail(f"{package}: bounded type {ftype} not expected", 1)
        if base not in _PRIMITIVES and "/" not in base:
            base = f"{package}/{base}"
        fields.append([name, base + ("[]" if array else "")])
    return fields


def rclpy_class(full):
    package, _, name = full.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def rclpy_from_json(cls, value):
    """A message of `cls` from JSON data, nested by the class's own field types."""
    msg = cls()
    types = cls.get_fields_and_field_types()
    if set(types) != set(value):
        pursuit_ros.fail(f"{cls.__name__}: sample keys {sorted(value)} differ from {sorted(types)}", 1)
    for name, ftype in types.items():
        v = value[name]
        inner = ftype[len("sequence<"):-1] if ftype.startswith("sequence<") else ftype
        if "/" in inner:
            sub = rclpy_class(inner.replace("/", "/msg/", 1))
            v = [rclpy_from_json(sub, x) for x in v] if ftype.startswith("sequence<") else rclpy_from_json(sub, v)
        elif ftype == "sequence<uint8>" or ftype == "sequence<octet>":
            v = bytes(v)
        setattr(msg, name, v)
    return msg


def rosbags_from_json(ts, full, value):
    """A rosbags message of type `full` from JSON data, nested by rosbags' own definitions."""
    import numpy as np
    from rosbags.typesys.base import Nodetype

    cls = ts.types[full]
    _, fields = ts.fielddefs[full]
    args = {}
    for name, (kind, detail) in fields:
        v = value[name]
        if kind == Nodetype.NAME:
            v = rosbags_from_json(ts, detail, v)
        elif kind == Nodetype.SEQUENCE:
            (ekind, edetail), _bound = detail
            if ekind == Nodetype.NAME:
                v = [rosbags_from_json(ts, edetail, x) for x in v]
            else:
                v = np.array(v, dtype=edetail[0] if isinstance(edetail, tuple) else edetail)
        args[name] = v
    return cls(**args)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--output", default="-", help="fixture file (default stdout)")
    args = p.parse_args(argv)

    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_KILTED)
    share = os.path.join(os.environ.get("VIRTUAL_ENV", sys.prefix), "share")
    samples = []
    for full, value in SAMPLES.items():
        package, _, name = full.split("/")
        if full in NO_WHEEL:
            msg = rosbags_from_json(ts, full, value)
            data = bytes(ts.serialize_cdr(msg, full))
            text = ts.generate_msgdef(full)[0].split("\n" + "=" * 80 + "\n")[0]
            type_hash = ts.hash_rihs01(full)
            source = "rosbags " + importlib.metadata.version("rosbags")
        else:
            cls = rclpy_class(full)
            msg = rclpy_from_json(cls, value)
            if pursuit_ros.to_jsonable(msg) != value:
                pursuit_ros.fail(f"{full}: value changed when stored in the message", 1)
            data = serialize_message(msg)
            if deserialize_message(data, cls) != msg:
                pursuit_ros.fail(f"{full}: rclpy does not round-trip its own bytes", 1)
            with open(os.path.join(share, package, "msg", f"{name}.msg"), encoding="utf-8") as f:
                text = f.read()
            with open(os.path.join(share, package, "msg", f"{name}.json"), encoding="utf-8") as f:
                described = json.load(f)
            hashes = {h["type_name"]: h["hash_string"] for h in described["type_hashes"]}
            type_hash = hashes[full]
            source = "rclpy " + importlib.metadata.version("ros-rclpy")
            # rosbags must agree with the wheel: then its TFMessage figures can be trusted.
            if ts.hash_rihs01(full) != type_hash:
                pursuit_ros.fail(f"{full}: rosbags hashes {ts.hash_rihs01(full)}, the wheel {type_hash}", 1)
            if bytes(ts.serialize_cdr(rosbags_from_json(ts, full, value), full)) != bytes(data):
                # rmw_fastrtps leaves padding uninitialised, so only lengths can be held equal.
                if len(ts.serialize_cdr(rosbags_from_json(ts, full, value), full)) != len(data):
                    pursuit_ros.fail(f"{full}: rosbags and rclpy encode different lengths", 1)
        samples.append(
            {
                "ros_type": full,
                "value": value,
                "cdr_hex": bytes(data).hex(),
                "fields": fields_of_msg_text(package, text),
                "type_hash": type_hash,
                "source": source,
            }
        )

    fixture = {
        "format": 1,
        "generator": "tests/ros/std_cdr_fixture.py",
        "samples": samples,
    }
    out = json.dumps(fixture, indent=1, ensure_ascii=False)
    if args.output == "-":
        print(out)
    else:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(out + "\n")
        print(f"std_cdr_fixture: wrote {len(samples)} samples to {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    import importlib.metadata  # noqa: F401  (importlib.metadata is a submodule)

    sys.exit(main(sys.argv[1:]))
