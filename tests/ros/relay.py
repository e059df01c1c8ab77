#!/usr/bin/env python3
"""Forwards the messages of one topic to another, unchanged: a gate a test puts between one
node and the rest of the run.

The test starts that node with a topic remapped to a side name, e.g. `-r pursuit/hello:=/held/hello`
or `-r pursuit/moves:=/held/moves`, so nothing it sends there reaches the others except
through this relay. The forwarded messages are the node's own, so what the others accept is
exactly what that node sent. Two uses:

- holding the start: the world waits for the held node's hello while rclpy recorders attach;
  starting the relay (with --until-state) releases the episode;
- holding a tick: with --hold-from-tick K, messages whose `tick` is K or later are kept back,
  so the world waits at tick K for that agent; --held-file is written when the first one is
  kept back, which tells the test that the run is at tick K (e.g. to kill the agent there).

Example (inside the virtualenv and the run's network namespace):
  relay.py --from /held/hello --to /run1/pursuit/hello --type Hello \\
           --until-state /run1/pursuit/world_state --timeout 60

Both ends use the QoS of the topic table entry of --type (or --qos-of). Stops at the first
WorldState on --until-state, at the first finished WorldState on --until-finished, after
--timeout seconds, or on SIGINT/SIGTERM, and prints a JSON summary
({"relayed": N, "held": N, "released": bool}).

Exit status: 0 when the --until-state/--until-finished state arrived (or, without either, when
anything was relayed); 1 otherwise; 2 on bad arguments.
"""

import argparse
import json
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--from", dest="source", required=True, metavar="TOPIC", help="absolute topic to read")
    p.add_argument("--to", dest="target", required=True, metavar="TOPIC", help="absolute topic to write")
    p.add_argument("--type", required=True, help="message type (Name or pursuit_msgs/msg/Name)")
    p.add_argument("--qos-of", default=None, metavar="NAME",
                   help="topic-table entry whose QoS to use (default: the entry of --type)")
    p.add_argument("--until-state", default=None, metavar="TOPIC",
                   help="stop at the first WorldState on this absolute topic")
    p.add_argument("--until-finished", default=None, metavar="TOPIC",
                   help="stop at the first WorldState with finished=true on this absolute topic")
    p.add_argument("--hold-from-tick", type=int, default=None, metavar="K",
                   help="keep back messages whose tick field is K or later")
    p.add_argument("--held-file", default=None, help="written when the first message is kept back")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds before giving up (default 60)")
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID or 0)")
    args = p.parse_args(argv)
    if not (args.source.startswith("/") and args.target.startswith("/")):
        pursuit_ros.fail("--from and --to must be absolute topic names")
    if args.timeout <= 0:
        pursuit_ros.fail("--timeout must be positive")
    if args.until_state and args.until_finished:
        pursuit_ros.fail("give --until-state or --until-finished, not both")
    if args.held_file and args.hold_from_tick is None:
        pursuit_ros.fail("--held-file needs --hold-from-tick")
    type_name = args.type.split("/")[-1]
    table = pursuit_ros.load_topics()
    entry = next(
        (t for t in table if (t["name"] == args.qos_of if args.qos_of else t["type"] == type_name)),
        None,
    )
    if entry is None:
        pursuit_ros.fail(f"no topic-table entry for {args.qos_of or type_name}")

    import rclpy
    from rclpy.executors import ExternalShutdownException

    cls = pursuit_ros.message_class(type_name)
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(args=None, domain_id=domain)
    node = rclpy.create_node(f"pursuit_relay_{os.getpid()}", start_parameter_services=False)
    qos = pursuit_ros.qos_profile(entry)
    writer = node.create_publisher(cls, args.target, qos)
    if args.hold_from_tick is not None and "tick" not in cls.get_fields_and_field_types():
        pursuit_ros.fail(f"{type_name} has no tick field to hold by")
    state = {"relayed": 0, "held": 0, "released": False, "stop": False}

    def forward(msg):
        if args.hold_from_tick is not None and msg.tick >= args.hold_from_tick:
            if state["held"] == 0 and args.held_file:
                with open(args.held_file, "w", encoding="utf-8") as f:
                    f.write(f"{msg.tick}\n")
            state["held"] += 1
            return
        writer.publish(msg)
        state["relayed"] += 1

    node.create_subscription(cls, args.source, forward, qos)
    watched = args.until_state or args.until_finished
    if watched:
        state_entry = next(t for t in table if t["type"] == "WorldState")

        def released(msg):
            if args.until_state or msg.finished:
                state["released"] = True

        node.create_subscription(
            pursuit_ros.message_class("WorldState"), watched, released,
            pursuit_ros.qos_profile(state_entry),
        )

    def request_stop(*_):
        state["stop"] = True

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)
    start = time.monotonic()
    try:
        while not (state["stop"] or state["released"]) and time.monotonic() - start < args.timeout:
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    summary = {
        "relayed": state["relayed"],
        "held": state["held"],
        "released": state["released"],
        "elapsed_s": round(time.monotonic() - start, 3),
    }
    print(json.dumps(summary, sort_keys=True))
    node.destroy_node()
    rclpy.try_shutdown()
    ok = state["released"] if watched else state["relayed"] > 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
