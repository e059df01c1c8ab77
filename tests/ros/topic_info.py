#!/usr/bin/env python3
"""`ros2 topic info -v TOPIC` as JSON, through rclpy's graph API.

Waits until the topic has at least --min-publishers publishers and --min-subscriptions
subscriptions (or --timeout passes), then prints one JSON object: `publishers` and
`subscriptions`, each a list of endpoints with `node` (namespace and name joined, as rclpy
reports them: `_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_` for an endpoint no node claims),
`type`, `reliability`, `durability` and `gid` (hex), sorted.

Exit status: 0 when the minimum counts were seen, 1 on timeout (the report shows what was
there), 2 on bad arguments.

Usage: topic_info.py TOPIC [--min-publishers N] [--min-subscriptions N] [--timeout S]
       (inside the virtualenv of launch_scripts/setup_ros_env.sh and the run's namespace)
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def endpoint(info):
    qos = info.qos_profile
    return {
        "node": f"{info.node_namespace.rstrip('/')}/{info.node_name}",
        "type": info.topic_type,
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "gid": bytes(info.endpoint_gid).hex(),
    }


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("topic", help="fully qualified topic name, e.g. /clock")
    p.add_argument("--min-publishers", type=int, default=0)
    p.add_argument("--min-subscriptions", type=int, default=0)
    p.add_argument("--timeout", type=float, default=30.0)
    args = p.parse_args(argv)
    if not args.topic.startswith("/"):
        pursuit_ros.fail("the topic must be fully qualified (start with /)")
    if args.timeout < 0 or args.min_publishers < 0 or args.min_subscriptions < 0:
        pursuit_ros.fail("--timeout and the minimum counts must not be negative")

    import rclpy

    rclpy.init(args=None, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    node = rclpy.create_node(f"pursuit_topic_info_{os.getpid()}", start_parameter_services=False)
    until = time.monotonic() + args.timeout
    while True:
        pubs = sorted((endpoint(i) for i in node.get_publishers_info_by_topic(args.topic)), key=json.dumps)
        subs = sorted((endpoint(i) for i in node.get_subscriptions_info_by_topic(args.topic)), key=json.dumps)
        done = len(pubs) >= args.min_publishers and len(subs) >= args.min_subscriptions
        if done or time.monotonic() >= until:
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({"topic": args.topic, "publishers": pubs, "subscriptions": subs}, sort_keys=True))
    node.destroy_node()
    rclpy.shutdown()
    return 0 if done else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
