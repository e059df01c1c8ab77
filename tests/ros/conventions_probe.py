#!/usr/bin/env python3
"""What a ROS user checks first on a node, seen through rclpy: its endpoints (type, the type
hash rmw reports, durability), its /parameter_events writer, `ros2 param describe`
(describe_parameters), a refused `ros2 param set`, and `~/get_type_description` for every
message type of its endpoints. ros2cli is not on PyPI; this does what its commands do.

For each --node /NS/NAME it waits (--timeout) until the node and its endpoints are in the
graph, then prints one JSON report:
  {"ok": true, "nodes": {"/ns/world": {
     "endpoints": [{"topic", "kind", "type", "type_hash", "durability"}],
     "parameter_events": [{"durability", "type_hash"}],
     "parameters": {"seed": {"type": 2, "description": "...", "read_only": true}},
     "set": {"successful": false, "reason": "..."},
     "type_descriptions": {"pkg/msg/T": {"successful", "failure_reason", "reference",
                           "rosidl_hash", "description_equal", "sources"}},
     "bad_hash": {"successful": false, "failure_reason": "..."}}}}
"rosidl_hash" is rosidl_generator_type_description's own hash of the description the node
returned; "reference" is the hash rosidl computed from the definition (--reference files:
tests/ros/type_hashes.py's output and std_cdr_fixture.py's), and the node is asked with it.

Exit status: 0; 1 when a node or its services do not answer within --timeout; 2 on bad
arguments.
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def load_references(paths):
    """type name -> (hash, type_description_msg or None)."""
    refs = {}
    for path in paths:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
        for name, t in data.get("types", {}).items():
            refs[name] = (t["hash"], t.get("type_description_msg"))
        for s in data.get("samples", []):
            if s.get("type_hash"):
                refs.setdefault(s["ros_type"], (s["type_hash"], None))
    return refs


def description_dict(msg):
    def individual(t):
        return {
            "type_name": t.type_name,
            "fields": [{
                "name": f.name,
                "type": {
                    "type_id": f.type.type_id,
                    "capacity": f.type.capacity,
                    "string_capacity": f.type.string_capacity,
                    "nested_type_name": f.type.nested_type_name,
                },
                "default_value": f.default_value,
            } for f in t.fields],
        }

    return {
        "type_description": individual(msg.type_description),
        "referenced_type_descriptions": [individual(t) for t in msg.referenced_type_descriptions],
    }


def endpoints_of(node, name, namespace):
    out = []
    for kind, by_node, info in (
        ("publisher", node.get_publisher_names_and_types_by_node, node.get_publishers_info_by_topic),
        ("subscription", node.get_subscriber_names_and_types_by_node, node.get_subscriptions_info_by_topic),
    ):
        for topic, _types in by_node(name, namespace):
            for e in info(topic):
                if e.node_name == name and e.node_namespace == namespace:
                    out.append({
                        "topic": topic,
                        "kind": kind,
                        "type": e.topic_type,
                        "type_hash": str(e.topic_type_hash),
                        "durability": e.qos_profile.durability.name.lower(),
                    })
    return out


def probe(node, target, refs, timeout, deadline):
    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters
    from type_description_interfaces.srv import GetTypeDescription
    from rosidl_generator_type_description import calculate_type_hash

    namespace, name = pursuit_ros.split_node_name(target)
    report = {}
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)
        if (name, namespace) in node.get_node_names_and_namespaces():
            endpoints = endpoints_of(node, name, namespace)
            if any(e["topic"] == "/parameter_events" for e in endpoints) and \
                    any(not e["topic"].startswith(("/rosout", "/parameter_events")) for e in endpoints):
                break
        if time.monotonic() > deadline:
            return None, f"{target} or its endpoints did not appear within the timeout"
    time.sleep(0.5)  # the last endpoints of the node's discovery burst
    rclpy.spin_once(node, timeout_sec=0.1)
    endpoints = endpoints_of(node, name, namespace)
    report["endpoints"] = [e for e in endpoints if e["topic"] != "/parameter_events"]
    report["parameter_events"] = [
        {"durability": e["durability"], "type_hash": e["type_hash"]}
        for e in endpoints if e["topic"] == "/parameter_events" and e["kind"] == "publisher"
    ]

    listing = pursuit_ros.call_service(node, node.create_client(ListParameters, f"{target}/list_parameters"),
                   ListParameters.Request(), timeout)
    if listing is None:
        return None, f"{target}/list_parameters did not answer"
    names = sorted(listing.result.names)
    described = pursuit_ros.call_service(node, node.create_client(DescribeParameters, f"{target}/describe_parameters"),
                     DescribeParameters.Request(names=names), timeout)
    if described is None:
        return None, f"{target}/describe_parameters did not answer"
    report["parameters"] = {
        d.name: {"type": d.type, "description": d.description, "read_only": d.read_only,
                 "dynamic_typing": d.dynamic_typing}
        for d in described.descriptors
    }
    if names:
        request = SetParameters.Request(parameters=[
            Parameter(name=names[0], value=ParameterValue(type=4, string_value="changed")),
        ])
        set_result = pursuit_ros.call_service(node, node.create_client(SetParameters, f"{target}/set_parameters"), request, timeout)
        if set_result is None:
            return None, f"{target}/set_parameters did not answer"
        r = set_result.results[0]
        report["set"] = {"name": names[0], "successful": r.successful, "reason": r.reason}

    client = node.create_client(GetTypeDescription, f"{target}/get_type_description")
    report["type_descriptions"] = {}
    for type_name in sorted({e["type"] for e in report["endpoints"]}):
        if type_name not in refs:
            continue
        reference, reference_description = refs[type_name]
        got = pursuit_ros.call_service(node, client, GetTypeDescription.Request(
            type_name=type_name, type_hash=reference, include_type_sources=True), timeout)
        if got is None:
            return None, f"{target}/get_type_description did not answer"
        entry = {"successful": got.successful, "failure_reason": got.failure_reason,
                 "reference": reference, "sources": sorted(s.type_name for s in got.type_sources)}
        if got.successful:
            d = description_dict(got.type_description)
            entry["returned_type"] = d["type_description"]["type_name"]
            entry["rosidl_hash"] = calculate_type_hash(d)
            if reference_description is not None:
                entry["description_equal"] = d == reference_description
        report["type_descriptions"][type_name] = entry
    bad = pursuit_ros.call_service(node, client, GetTypeDescription.Request(
        type_name="pursuit_msgs/msg/Nothing", type_hash="RIHS01_" + "0" * 64), timeout)
    if bad is None:
        return None, f"{target}/get_type_description did not answer"
    report["bad_hash"] = {"successful": bad.successful, "failure_reason": bad.failure_reason}
    return report, None


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--node", action="append", required=True, metavar="/NS/NAME")
    p.add_argument("--reference", action="append", default=[], metavar="FILE",
                   help="type hashes computed by rosidl (type_hashes.py, std_cdr_fixture.py output)")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds for everything (default 30)")
    p.add_argument("--output", default="-", help="report file (default stdout)")
    args = p.parse_args(argv)
    refs = load_references(args.reference)

    import rclpy

    rclpy.init(args=None)
    node = rclpy.create_node(f"pursuit_conventions_probe_{os.getpid()}", start_parameter_services=False)
    start = time.monotonic()
    deadline = start + args.timeout
    report = {"ok": True, "nodes": {}}
    for target in args.node:
        got, error = probe(node, target, refs, max(1.0, deadline - time.monotonic()), deadline)
        if error:
            report["ok"] = False
            report["error"] = error
            return pursuit_ros.finish_report(report, args.output, node, start, 1)
        report["nodes"][target] = got
    return pursuit_ros.finish_report(report, args.output, node, start, 0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
