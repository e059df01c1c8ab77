#!/usr/bin/env python3
"""A stand-in for the pursuit nodes, in rclpy, so the helpers here can be tested without them.

It offers every topic of tests/ros/topics.json with the table's QoS, declares a few
parameters, waits for a subscriber on the world state, then publishes one sample (from
cdr_fixture.py) on each topic and --ticks WorldStates, the last one finished=true, followed by
an EpisodeResult; it stays in the graph for --hold seconds so probes can find it.
"""

import argparse
import copy
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402
from cdr_fixture import SAMPLES  # noqa: E402


def main(argv):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--name", default="world")
    p.add_argument("--namespace", default="/")
    p.add_argument("--ticks", type=int, default=10)
    p.add_argument("--period", type=float, default=0.02, help="seconds between states")
    p.add_argument("--wait", type=float, default=20.0, help="seconds to wait for a subscriber")
    p.add_argument("--hold", type=float, default=5.0, help="seconds to stay up after the result")
    args = p.parse_args(argv)
    if args.ticks < 1:
        pursuit_ros.fail("--ticks must be at least 1")

    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    try:
        return run(args)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0  # stopped by the caller (rclpy turns SIGTERM into a shutdown)
    finally:
        rclpy.try_shutdown()


def run(args):
    import rclpy
    from rclpy.parameter import Parameter

    node = rclpy.create_node(args.name, namespace=args.namespace)
    node.declare_parameters(
        "",
        [
            ("seed", 2024),
            ("case_name", "case1"),
            ("tick_period", args.period),
            ("expected_pursuers", [0, 1, 2]),
            ("headless", True),
        ],
    )
    node.set_parameters([Parameter("seed", value=7)])

    publishers = {}
    for t in pursuit_ros.load_topics():
        cls = pursuit_ros.message_class(t["type"])
        publishers[t["type"]] = (cls, node.create_publisher(cls, pursuit_ros.resolve(args.namespace, t["name"]),
                                                            pursuit_ros.qos_profile(t)))

    world_pub = publishers["WorldState"][1]
    if not pursuit_ros.wait_until(node, lambda: world_pub.get_subscription_count() > 0, args.wait):
        pursuit_ros.fail("nobody subscribed to the world state", 1)
    time.sleep(0.3)  # let the other subscriptions of the same reader node match too

    for type_name, (cls, pub) in publishers.items():
        if type_name not in ("WorldState", "EpisodeResult"):
            pub.publish(pursuit_ros.from_jsonable(cls, SAMPLES[type_name]))
    for tick in range(args.ticks):
        state = copy.deepcopy(SAMPLES["WorldState"])
        state.update(tick=tick, finished=tick == args.ticks - 1)
        world_pub.publish(pursuit_ros.from_jsonable(publishers["WorldState"][0], state))
        rclpy.spin_once(node, timeout_sec=args.period)
    cls, pub = publishers["EpisodeResult"]
    pub.publish(pursuit_ros.from_jsonable(cls, SAMPLES["EpisodeResult"]))

    end = time.monotonic() + args.hold
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
