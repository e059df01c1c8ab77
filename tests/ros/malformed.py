#!/usr/bin/env python3
"""A raw DDS peer: publishes samples that do not decode (truncated CDR) on a topic of a running
episode, over real DDS.

It waits for the world's state of --after-tick (a paced run, so that they land in the middle),
then publishes --count raw samples on --topic (default pursuit/moves) with the topic's type and
QoS: a CDR encapsulation header and three bytes, far too short for the message. The test checks
that the reader counted and logged them at a limited rate and that the trajectory is unchanged.

Prints a JSON report: {"ok": bool, "sent": N, "topic": ...}. Exit status: 0 when everything was
sent, 1 otherwise (the report says why), 2 on bad arguments.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--namespace", default="/", help="namespace of the run (default /)")
    p.add_argument("--topic", default="pursuit/moves", help="topic of the topic table (default pursuit/moves)")
    p.add_argument("--count", type=int, default=1000, help="samples to send (default 1000)")
    p.add_argument("--after-tick", type=int, default=3, help="send once the world's state reaches it (default 3)")
    p.add_argument("--settle", type=float, default=1.0, help="seconds to stay after sending (default 1)")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds for each wait (default 60)")
    p.add_argument("--output", default="-", help="report file (default stdout)")
    args = p.parse_args(argv)
    if args.count < 1 or args.timeout <= 0 or args.settle < 0:
        pursuit_ros.fail("--count must be positive, --timeout positive and --settle not negative")

    import rclpy

    domain = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(args=None, domain_id=domain)
    node = rclpy.create_node(f"pursuit_malformed_{os.getpid()}", start_parameter_services=False)
    table = {t["name"]: t for t in pursuit_ros.load_topics()}
    if args.topic not in table:
        pursuit_ros.fail(f"no topic {args.topic} in the topic table")
    t = table[args.topic]
    writer = node.create_publisher(pursuit_ros.message_class(t["type"]),
                                   pursuit_ros.resolve(args.namespace, args.topic), pursuit_ros.qos_profile(t))
    s = table["pursuit/world_state"]
    ticks = []
    node.create_subscription(pursuit_ros.message_class(s["type"]),
                             pursuit_ros.resolve(args.namespace, "pursuit/world_state"),
                             lambda m: ticks.append(m.tick), pursuit_ros.qos_profile(s))
    report = {"ok": False, "sent": 0, "topic": args.topic}

    def spin_until(predicate, what):
        deadline = time.monotonic() + args.timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            rclpy.spin_once(node, timeout_sec=0.02)
        report["error"] = f"gave up waiting for {what}"
        return False

    ok = spin_until(lambda: any(k >= args.after_tick for k in ticks), f"tick {args.after_tick}") and \
        spin_until(lambda: writer.get_subscription_count() >= 1, "a matched reader")
    if ok:
        # Little-endian CDR encapsulation, then three bytes of a message that needs dozens.
        blob = bytes([0x00, 0x01, 0x00, 0x00, 0x01, 0x02, 0x03])
        # In bursts of a quarter of the writer's keep-last depth with a pause between: a
        # reliable keep-last writer replaces samples its reader has not acknowledged yet, so a
        # single burst of 1000 reached the reader only in part on a loaded machine (479 once).
        burst = max(1, pursuit_ros.qos_profile(t).depth // 4)
        for i in range(args.count):
            writer.publish(blob)
            report["sent"] += 1
            if (i + 1) % burst == 0:
                rclpy.spin_once(node, timeout_sec=0.01)
                time.sleep(0.01)
        end = time.monotonic() + args.settle
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        report["ok"] = True
    pursuit_ros.write_json(report, args.output)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
