#!/usr/bin/env python3
"""The RIHS01 type hashes and type descriptions of pursuit_msgs, computed by rosidl itself.

Runs the code a `colcon build` of the package runs, from the PyPI wheels of the virtualenv:
rosidl_adapter translates each msg/*.msg file to .idl, and rosidl_generator_type_description
(`generate_type_hash`) writes each type's description and hash, in a scratch directory. Types
of other packages that a message refers to are looked up in the virtualenv's share/ (their
wheels ship the .json files). Writes
  {"format": 1, "rosidl": {"version": "..."},
   "types": {"pursuit_msgs/msg/Move": {"hash": "RIHS01_...", "type_description_msg": {...}}}}
msgs/tests/type_hash_rosidl.rs compares the Rust hashes with it (PURSUIT_TYPE_HASH_FIXTURE).
No DDS: it starts no participant.

Exit status: 0; 1 when rosidl fails; 2 on bad arguments.
"""

import argparse
import contextlib
import importlib.metadata
import io
import json
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_MSG_DIR = HERE.parent.parent / "msgs" / "msg"


def rosidl_hashes(package, msg_dir, share):
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import generate_type_hash

    with tempfile.TemporaryDirectory(prefix="pursuit-type-hash-") as tmp:
        tmp = Path(tmp)
        package_dir = tmp / "src"
        (package_dir / "msg").mkdir(parents=True)
        idl_dir = tmp / "idl"
        (idl_dir / "msg").mkdir(parents=True)
        names = sorted(p.stem for p in msg_dir.glob("*.msg"))
        if not names:
            raise SystemExit(f"type_hashes.py: no .msg files in {msg_dir}")
        idl_tuples = []
        quiet = io.StringIO()
        for name in names:
            (package_dir / "msg" / f"{name}.msg").write_bytes((msg_dir / f"{name}.msg").read_bytes())
            with contextlib.redirect_stdout(quiet):
                convert_msg_to_idl(package_dir, package, Path("msg") / f"{name}.msg", idl_dir / "msg")
            idl_tuples.append(f"{idl_dir}:msg/{name}.idl")
        include_paths = [
            f"{d.name}:{d}" for d in sorted(share.iterdir()) if d.is_dir() and d.name != package
        ] if share.is_dir() else []
        out_dir = tmp / "out"
        args_file = tmp / "args.json"
        args_file.write_text(json.dumps({
            "package_name": package,
            "output_dir": str(out_dir),
            "idl_tuples": idl_tuples,
            "include_paths": include_paths,
        }))
        generate_type_hash(str(args_file))
        types = {}
        for name in names:
            content = json.loads((out_dir / "msg" / f"{name}.json").read_text())
            full = f"{package}/msg/{name}"
            hashes = {h["type_name"]: h["hash_string"] for h in content["type_hashes"]}
            types[full] = {
                "hash": hashes[full],
                "type_description_msg": content["type_description_msg"],
            }
        return types


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--msg-dir", type=Path, default=DEFAULT_MSG_DIR, help="the .msg files (default msgs/msg)")
    p.add_argument("--package", default="pursuit_msgs")
    p.add_argument("--output", default="-", help="output file (default stdout)")
    args = p.parse_args(argv)
    if not args.msg_dir.is_dir():
        print(f"type_hashes.py: {args.msg_dir} is not a directory", file=sys.stderr)
        return 2
    share = Path(os.environ.get("VIRTUAL_ENV", sys.prefix)) / "share"
    try:
        types = rosidl_hashes(args.package, args.msg_dir.resolve(), share)
    except Exception as e:  # rosidl's own errors, with the file it failed on
        print(f"type_hashes.py: rosidl failed: {e!r}", file=sys.stderr)
        return 1
    report = {
        "format": 1,
        "rosidl": {
            "version": importlib.metadata.version("ros-rosidl-generator-type-description"),
        },
        "types": types,
    }
    text = json.dumps(report, indent=1, sort_keys=True) + "\n"
    if args.output == "-":
        sys.stdout.write(text)
    else:
        Path(args.output).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
