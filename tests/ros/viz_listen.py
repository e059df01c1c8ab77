#!/usr/bin/env python3
"""Listens to the visualizer's topics with the standard rclpy message types and writes what
arrived as JSON lines: one per MarkerArray (the tick from the tick marker, every pursuer's and
evader's marker position, colour alpha and label) and one per OccupancyGrid (topic, size,
origin, resolution, frame, the extreme values). The graph's type of every visualizer topic,
/tf_static included (tf2_msgs has no wheel, so it is not decoded), goes in a last `graph` line.

It writes --ready-file once its markers reader has matched a publisher, and ends --idle seconds
after the last message (or after --timeout).

Usage: viz_listen.py --groups N [--namespace NS] --output FILE --ready-file FILE
"""

import argparse
import json
import os
import re
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--groups", type=int, required=True, help="payoff grid topics group_0..N-1")
    p.add_argument("--namespace", default="")
    p.add_argument("--output", required=True)
    p.add_argument("--ready-file", required=True)
    p.add_argument("--idle", type=float, default=4.0)
    p.add_argument("--timeout", type=float, default=240.0)
    args = p.parse_args(argv)

    import rclpy
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import MarkerArray

    rclpy.init(args=None, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    node = rclpy.create_node(f"viz_listen_{os.getpid()}", start_parameter_services=False)
    # As a viewer subscribes: reliable, transient local (the writers offer it), deep enough
    # that a burst of ticks is not dropped on this side.
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    out = open(args.output, "w", encoding="utf-8")
    state = {"last": None, "stop": False, "seq": 0}

    def write(record):
        state["seq"] += 1
        record["seq"] = state["seq"]
        out.write(json.dumps(record) + "\n")
        out.flush()
        state["last"] = time.monotonic()

    def on_markers(msg):
        tick = None
        pursuers, evaders, labels, frames = {}, {}, {}, set()
        for m in msg.markers:
            frames.add(m.header.frame_id)
            pos = [m.pose.position.x, m.pose.position.y]
            if m.ns == "tick":
                found = re.match(r"tick (\d+)", m.text)
                tick = int(found.group(1)) if found else None
            elif m.ns == "pursuers":
                pursuers[m.id] = pos
            elif m.ns == "evaders":
                evaders[m.id] = pos + [m.color.a]
            elif m.ns == "evader_labels":
                labels[m.id] = m.text
        write({"kind": "markers", "tick": tick, "pursuers": pursuers, "evaders": evaders,
               "labels": labels, "frames": sorted(frames), "count": len(msg.markers)})

    def on_grid(topic):
        def cb(msg):
            data = list(msg.data)
            write({"kind": "grid", "topic": topic, "width": msg.info.width, "height": msg.info.height,
                   "origin": [msg.info.origin.position.x, msg.info.origin.position.y],
                   "resolution": msg.info.resolution, "frame": msg.header.frame_id,
                   "cells": len(data), "max": max(data) if data else None,
                   "min": min(data) if data else None})
        return cb

    markers_topic = pursuit_ros.resolve(args.namespace, "pursuit/markers")
    subs = [node.create_subscription(MarkerArray, markers_topic, on_markers, qos)]
    grid_topics = [pursuit_ros.resolve(args.namespace, "pursuit/map")] + [
        pursuit_ros.resolve(args.namespace, f"pursuit/payoff/group_{k}") for k in range(args.groups)
    ]
    for t in grid_topics:
        subs.append(node.create_subscription(OccupancyGrid, t, on_grid(t), qos))

    def request_stop(*_):
        state["stop"] = True

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)
    start = time.monotonic()
    ready = False
    while not state["stop"]:
        rclpy.spin_once(node, timeout_sec=0.05)
        if not ready and subs[0].get_publisher_count() >= 1:
            with open(args.ready_file + ".tmp", "w", encoding="utf-8") as f:
                f.write("ready\n")
            os.replace(args.ready_file + ".tmp", args.ready_file)
            ready = True
        now = time.monotonic()
        if state["last"] is not None and now - state["last"] > args.idle:
            break
        if now - start > args.timeout:
            break
    types = dict(node.get_topic_names_and_types())
    wanted = [markers_topic, "/tf_static"] + grid_topics
    write({"kind": "graph", "types": {t: types.get(t, []) for t in wanted}})
    out.close()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
