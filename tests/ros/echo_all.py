#!/usr/bin/env python3
"""Subscribes to every pursuit topic and records what arrives as JSON lines.

One line per received message:
  {"seq": 17, "t": 1.234567, "topic": "/pursuit/world_state",
   "type": "pursuit_msgs/msg/WorldState", "msg": {...}}
where t is seconds since the subscriptions were created and msg holds the fields as plain JSON
(unbounded arrays as lists), ready to compare with a run's trace.

Stops after --duration seconds, or --linger seconds after the first WorldState with
finished=true (so the EpisodeResult that follows it is recorded too), or on SIGINT/SIGTERM.
A summary (counts per topic, whether the episode finished) goes to stderr.

With --ready-file, the file is written (holding the matched publisher count of every topic)
once each subscription has matched at least the publishers --ready-min asks for, so a test can
hold the start of an episode until this recorder is attached.

--depth deepens every reader's history beyond the table's: a lockstep episode runs hundreds of
ticks per second, faster than Python takes samples out of the reader, and a keep-last reader
as shallow as the writers would drop the oldest ones.

Exit status: 0, or 1 with --require-finished when no finished WorldState arrived.
"""

import argparse
import json
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--namespace", default="/", help="namespace relative topic names resolve in (default /)")
    p.add_argument("--topics", nargs="*", default=None, metavar="NAME",
                   help="only these topics of tests/ros/topics.json (relative names as listed there)")
    p.add_argument("--duration", type=float, default=60.0, help="maximum seconds to record (default 60)")
    p.add_argument("--linger", type=float, default=1.0,
                   help="seconds to keep recording after the finished WorldState (default 1)")
    p.add_argument("--no-stop-on-finished", dest="stop_on_finished", action="store_false",
                   help="record for the whole --duration")
    p.add_argument("--require-finished", action="store_true",
                   help="exit 1 when no WorldState with finished=true arrived")
    p.add_argument("--depth", type=int, default=None,
                   help="reader history depth for every topic (default: the table's)")
    p.add_argument("--ready-file", default=None,
                   help="write this file once every --ready-min is met")
    p.add_argument("--ready-min", action="append", default=[], metavar="NAME=N",
                   help="topic (relative name as in topics.json) and the publishers it must have matched")
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID or 0)")
    p.add_argument("--output", default="-", help="JSON lines file (default stdout)")
    args = p.parse_args(argv)
    if args.duration <= 0 or args.linger < 0:
        pursuit_ros.fail("--duration must be positive and --linger not negative")
    if args.depth is not None and args.depth < 1:
        pursuit_ros.fail("--depth must be positive")
    ready = {}
    for spec in args.ready_min:
        name, _, count = spec.partition("=")
        if not name or not count.isdigit():
            pursuit_ros.fail(f"bad --ready-min {spec!r} (want NAME=N)")
        ready[name] = int(count)
    if ready and not args.ready_file:
        pursuit_ros.fail("--ready-min needs --ready-file")
    args.ready_min = ready
    return args


def main(argv):
    args = parse_args(argv)
    table = pursuit_ros.load_topics()
    if args.topics is not None:
        known = {t["name"] for t in table}
        unknown = [t for t in args.topics if t not in known]
        if unknown:
            pursuit_ros.fail(f"unknown topics {unknown}; known: {sorted(known)}")
        table = [t for t in table if t["name"] in args.topics]
    listed = {t["name"] for t in table}
    unknown = sorted(set(args.ready_min) - listed)
    if unknown:
        pursuit_ros.fail(f"--ready-min names topics not recorded: {unknown}")

    import rclpy
    from rclpy.executors import ExternalShutdownException

    out = sys.stdout if args.output == "-" else open(args.output, "w", encoding="utf-8")
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(args=None, domain_id=domain)
    node = rclpy.create_node(f"pursuit_echo_all_{os.getpid()}", start_parameter_services=False)

    start = time.monotonic()
    counts = {}
    state = {"seq": 0, "finished_at": None, "stop": False}

    def on_message(topic_name, type_name, msg):
        state["seq"] += 1
        record = {
            "seq": state["seq"],
            "t": round(time.monotonic() - start, 6),
            "topic": topic_name,
            "type": type_name,
            "msg": pursuit_ros.to_jsonable(msg),
        }
        out.write(json.dumps(record, ensure_ascii=False) + "\n")
        out.flush()
        counts[topic_name] = counts.get(topic_name, 0) + 1
        if type_name.endswith("/WorldState") and getattr(msg, "finished", False) and state["finished_at"] is None:
            state["finished_at"] = time.monotonic()

    subscriptions = {}
    for t in table:
        name = pursuit_ros.resolve(args.namespace, t["name"])
        type_name = f"{pursuit_ros.PACKAGE}/msg/{t['type']}"
        cls = pursuit_ros.message_class(t["type"])
        counts[name] = 0
        qos = pursuit_ros.qos_profile(t)
        if args.depth is not None:
            qos.depth = max(args.depth, t["depth"])
        subscriptions[t["name"]] = node.create_subscription(
            cls,
            name,
            lambda msg, n=name, ty=type_name: on_message(n, ty, msg),
            qos,
        )

    def check_ready():
        matched = {n: s.get_publisher_count() for n, s in subscriptions.items()}
        if all(matched[n] >= want for n, want in args.ready_min.items()):
            with open(args.ready_file + ".tmp", "w", encoding="utf-8") as f:
                json.dump({"matched_publishers": matched}, f, sort_keys=True)
            os.replace(args.ready_file + ".tmp", args.ready_file)
            return True
        return False

    def request_stop(*_):
        state["stop"] = True

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)

    deadline = start + args.duration
    ready = args.ready_file is None
    try:
        while not state["stop"]:
            if not ready:
                ready = check_ready()
            now = time.monotonic()
            if now >= deadline:
                break
            if args.stop_on_finished and state["finished_at"] is not None and now >= state["finished_at"] + args.linger:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass

    finished = state["finished_at"] is not None
    summary = {
        "recorded": state["seq"],
        "elapsed_s": round(time.monotonic() - start, 3),
        "finished": finished,
        "counts": counts,
    }
    print(json.dumps(summary, sort_keys=True), file=sys.stderr)
    if out is not sys.stdout:
        out.close()
    node.destroy_node()
    rclpy.try_shutdown()
    return 1 if args.require_finished and not finished else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
