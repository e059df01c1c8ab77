#!/usr/bin/env python3
"""Follows the sim time as a ROS 2 node with use_sim_time does, and reads the result late.

A node with `use_sim_time:=true` subscribes to /clock (rosgraph_msgs/Clock); for every clock
message this writes a JSON line with the message's time and the node's own clock read when it
is handled (`ns` and `node_ns`), and the node's clock at the end (`final_node_ns`). Once /clock has been quiet for --quiet seconds (the run is
over), it subscribes to /pursuit/result (reliable, transient local, as `ros2 topic echo` does
against that writer) and writes a `result` line with the result's trajectory hash, or
`"result": null` if nothing came within --late-wait seconds: the world's linger is what makes
a late reader see it.

With --stamps it also follows what a user of `ros2 topic delay` and of rqt_console sees with
sim time: a `state` line per WorldState (tick, episode, header stamp and frame, and the node's
sim clock when it is handled, so `node_ns - stamp_ns` is what `ros2 topic delay` computes), and
a `rosout` line per /rosout record (logger name, stamp, text).

Usage: clock_listen.py --output FILE [--namespace NS] [--stamps] [--quiet S] [--late-wait S]
                       [--timeout S]
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--output", required=True)
    p.add_argument("--namespace", default="")
    p.add_argument("--stamps", action="store_true", help="also the states' and /rosout's stamps")
    p.add_argument("--quiet", type=float, default=0.6)
    p.add_argument("--late-wait", type=float, default=5.0)
    p.add_argument("--timeout", type=float, default=240.0)
    args = p.parse_args(argv)

    import rclpy
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init(args=None, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    node = rclpy.create_node(
        f"clock_listen_{os.getpid()}",
        parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)],
        start_parameter_services=False,
    )
    out = open(args.output, "w", encoding="utf-8")
    state = {"last": None}

    def on_clock(msg):
        ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        # The node's clock, moved by rclpy's own TimeSource subscription to /clock: it may have
        # handled this message already, a later one, or not yet.
        out.write(json.dumps({"ns": ns, "node_ns": node.get_clock().now().nanoseconds,
                              "wall": time.time()}) + "\n")
        out.flush()
        state["last"] = time.monotonic()

    # As rclpy's own TimeSource subscribes: best effort, depth 1 would drop a burst here, so
    # keep more.
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Clock, "/clock", on_clock, qos)
    topics = {t["name"]: t for t in pursuit_ros.load_topics()}
    if args.stamps:
        from rcl_interfaces.msg import Log

        def stamp_ns(t):
            return t.sec * 1_000_000_000 + t.nanosec

        def on_state(msg):
            out.write(json.dumps({"state": msg.tick, "episode": msg.episode,
                                  "stamp_ns": stamp_ns(msg.header.stamp), "frame": msg.header.frame_id,
                                  "node_ns": node.get_clock().now().nanoseconds}) + "\n")

        def on_log(msg):
            out.write(json.dumps({"rosout": msg.name, "stamp_ns": stamp_ns(msg.stamp), "msg": msg.msg}) + "\n")

        state_topic = topics["pursuit/world_state"]
        node.create_subscription(pursuit_ros.message_class(state_topic["type"]),
                                 pursuit_ros.resolve(args.namespace, "pursuit/world_state"),
                                 on_state, pursuit_ros.qos_profile(state_topic))
        # Best effort matches any /rosout writer, reliable or not.
        node.create_subscription(Log, "/rosout", on_log,
                                 QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                                            reliability=ReliabilityPolicy.BEST_EFFORT))
    start = time.monotonic()
    while True:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        if state["last"] is not None and now - state["last"] > args.quiet:
            break
        if now - start > args.timeout:
            break

    result_topic = topics["pursuit/result"]
    got = {"hash": None}

    def on_result(msg):
        got["hash"] = msg.trajectory_hash

    classes = pursuit_ros.message_class(result_topic["type"])
    node.create_subscription(classes, pursuit_ros.resolve(args.namespace, "pursuit/result"),
                             on_result, pursuit_ros.qos_profile(result_topic))
    asked = time.monotonic()
    while got["hash"] is None and time.monotonic() < asked + args.late_wait:
        rclpy.spin_once(node, timeout_sec=0.05)
    out.write(json.dumps({"result": got["hash"], "after_s": time.monotonic() - asked,
                          "final_node_ns": node.get_clock().now().nanoseconds}) + "\n")
    out.close()
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
