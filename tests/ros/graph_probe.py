#!/usr/bin/env python3
"""Waits until expected nodes and topics appear in the ROS 2 graph and prints a JSON report.

Examples (inside the virtualenv and inside the run's network namespace):
  graph_probe.py --node /pursuit/world --node /pursuit/pursuer_0 --all-topics --timeout 20
  graph_probe.py --topic /pursuit/world_state=pursuit_msgs/msg/WorldState

With --count TOPIC=PUBS:SUBS it also waits until that topic has exactly PUBS publishers and
SUBS subscribers (either may be `*`); the report lists the differences in count_mismatches.

Exit status: 0 when everything expected was seen, 1 on timeout (the report names what is
missing), 2 on bad arguments. The probe's own node is left out of the report.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--node", action="append", default=[], metavar="/NS/NAME",
                   help="expected node, fully qualified (a bare name means namespace /)")
    p.add_argument("--topic", action="append", default=[], metavar="NAME[=TYPE]",
                   help="expected topic, optionally with its ROS type (pkg/msg/Type)")
    p.add_argument("--all-topics", action="store_true",
                   help="expect every topic of tests/ros/topics.json with its type")
    p.add_argument("--namespace", default="/",
                   help="namespace that relative topic names resolve in (default /)")
    p.add_argument("--min-publishers", type=int, default=0,
                   help="also wait until every expected topic has this many publishers")
    p.add_argument("--count", action="append", default=[], metavar="TOPIC=PUBS:SUBS",
                   help="exact publisher and subscriber counts of an expected topic (`*` for any)")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait (default 30)")
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID or 0)")
    p.add_argument("--output", default="-", help="report file (default stdout)")
    args = p.parse_args(argv)
    if args.timeout < 0:
        pursuit_ros.fail("--timeout must not be negative")
    counts = {}
    for spec in args.count:
        name, _, numbers = spec.partition("=")
        pubs, _, subs = numbers.partition(":")
        if not name or not all(n == "*" or n.isdigit() for n in (pubs, subs)):
            pursuit_ros.fail(f"bad --count {spec!r} (want TOPIC=PUBS:SUBS)")
        counts[pursuit_ros.resolve(args.namespace, name)] = tuple(None if n == "*" else int(n) for n in (pubs, subs))
    args.count = counts
    return args


def expected_topics(args):
    """{fully qualified topic name: expected type or None}."""
    topics = {}
    if args.all_topics:
        for t in pursuit_ros.load_topics():
            topics[pursuit_ros.resolve(args.namespace, t["name"])] = f"{pursuit_ros.PACKAGE}/msg/{t['type']}"
    for spec in args.topic:
        name, _, type_name = spec.partition("=")
        if not name:
            pursuit_ros.fail(f"bad --topic {spec!r}")
        topics[pursuit_ros.resolve(args.namespace, name)] = type_name or None
    for name in args.count:
        topics.setdefault(name, None)
    return topics


def main(argv):
    args = parse_args(argv)
    want_nodes = sorted({pursuit_ros.join_node_name(*pursuit_ros.split_node_name(n)) for n in args.node})
    want_topics = expected_topics(args)
    if not want_nodes and not want_topics:
        pursuit_ros.fail("nothing to wait for: give --node, --topic or --all-topics")

    import rclpy

    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(args=None, domain_id=domain)
    own_name = f"pursuit_graph_probe_{os.getpid()}"
    node = rclpy.create_node(own_name, start_parameter_services=False)
    own_full = pursuit_ros.join_node_name(node.get_namespace(), own_name)
    start = time.monotonic()
    state = {}

    def snapshot():
        nodes = sorted(
            {pursuit_ros.join_node_name(ns, n) for n, ns in node.get_node_names_and_namespaces()} - {own_full}
        )
        topics = {name: sorted(types) for name, types in node.get_topic_names_and_types()}
        missing_nodes = [n for n in want_nodes if n not in nodes]
        missing_topics, mismatches, counts = [], [], {}
        for name, type_name in sorted(want_topics.items()):
            if name not in topics:
                missing_topics.append(name)
                continue
            if type_name and type_name not in topics[name]:
                mismatches.append({"topic": name, "expected": type_name, "seen": topics[name]})
            counts[name] = {
                "publishers": node.count_publishers(name),
                "subscribers": node.count_subscribers(name),
            }
        short = [n for n, c in counts.items() if c["publishers"] < args.min_publishers]
        count_mismatches = []
        for name, (pubs, subs) in sorted(args.count.items()):
            seen = counts.get(name)
            if seen is None:
                continue  # already missing
            if (pubs is not None and seen["publishers"] != pubs) or (subs is not None and seen["subscribers"] != subs):
                count_mismatches.append({"topic": name, "expected": [pubs, subs],
                                         "seen": [seen["publishers"], seen["subscribers"]]})
        state.update(
            nodes=nodes,
            topics={n: {"types": t, **counts.get(n, {})} for n, t in sorted(topics.items())},
            missing_nodes=missing_nodes,
            missing_topics=missing_topics,
            type_mismatches=mismatches,
            too_few_publishers=short,
            count_mismatches=count_mismatches,
        )
        return not (missing_nodes or missing_topics or mismatches or short or count_mismatches)

    try:
        ok = pursuit_ros.wait_until(node, snapshot, args.timeout)
    except KeyboardInterrupt:
        ok = False
    report = {
        "ok": bool(ok),
        "elapsed_s": round(time.monotonic() - start, 3),
        "domain_id": domain,
        "expected_nodes": want_nodes,
        "expected_topics": want_topics,
        **state,
    }
    pursuit_ros.write_json(report, args.output)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
