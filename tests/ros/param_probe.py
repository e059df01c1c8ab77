#!/usr/bin/env python3
"""Lists and reads a node's parameters through the ROS 2 parameter services, as
`ros2 param dump` would (ros2cli is not on PyPI, so this stands in for it).

Calls <node>/list_parameters (rcl_interfaces/srv/ListParameters), then
<node>/get_parameters (rcl_interfaces/srv/GetParameters) and prints:
  {"node": "/pursuit/world", "parameters": {"seed": {"type": "integer", "value": 7}, ...}}

Exit status: 0; 1 when the services do not answer within --timeout or a requested parameter
is not set; 2 on bad arguments.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402

# rcl_interfaces/msg/ParameterType values, and the ParameterValue field holding each.
TYPES = {
    0: ("not_set", None),
    1: ("bool", "bool_value"),
    2: ("integer", "integer_value"),
    3: ("double", "double_value"),
    4: ("string", "string_value"),
    5: ("byte_array", "byte_array_value"),
    6: ("bool_array", "bool_array_value"),
    7: ("integer_array", "integer_array_value"),
    8: ("double_array", "double_array_value"),
    9: ("string_array", "string_array_value"),
}


def convert(parameter_value):
    type_name, field = TYPES.get(parameter_value.type, (f"unknown_{parameter_value.type}", None))
    value = pursuit_ros.to_jsonable(getattr(parameter_value, field)) if field else None
    return {"type": type_name, "value": value}


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--node", required=True, metavar="/NS/NAME", help="fully qualified node name")
    p.add_argument("--name", action="append", default=[], metavar="PARAM",
                   help="read only these parameters (default: every listed one)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds per service call (default 10)")
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID or 0)")
    p.add_argument("--output", default="-", help="report file (default stdout)")
    args = p.parse_args(argv)
    if args.timeout <= 0:
        pursuit_ros.fail("--timeout must be positive")
    target = pursuit_ros.join_node_name(*pursuit_ros.split_node_name(args.node))

    import rclpy
    from rcl_interfaces.srv import GetParameters, ListParameters

    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(args=None, domain_id=domain)
    node = rclpy.create_node(f"pursuit_param_probe_{os.getpid()}", start_parameter_services=False)
    start = time.monotonic()
    report = {"node": target, "ok": False}
    try:
        names = args.name
        if not names:
            listing = pursuit_ros.call_service(node, node.create_client(ListParameters, f"{target}/list_parameters"),
                           ListParameters.Request(), args.timeout)
            if listing is None:
                report["error"] = f"{target}/list_parameters did not answer within {args.timeout} s"
                return pursuit_ros.finish_report(report, args.output, node, start, 1)
            names = sorted(listing.result.names)
        got = pursuit_ros.call_service(node, node.create_client(GetParameters, f"{target}/get_parameters"),
                   GetParameters.Request(names=list(names)), args.timeout)
        if got is None:
            report["error"] = f"{target}/get_parameters did not answer within {args.timeout} s"
            return pursuit_ros.finish_report(report, args.output, node, start, 1)
        if len(got.values) != len(names):
            report["error"] = f"asked for {len(names)} parameters, got {len(got.values)} values"
            return pursuit_ros.finish_report(report, args.output, node, start, 1)
        report["parameters"] = {n: convert(v) for n, v in zip(names, got.values)}
        unset = [n for n, v in report["parameters"].items() if v["type"] == "not_set"]
        report["ok"] = not (args.name and unset)
        if unset:
            report["not_set"] = unset
        return pursuit_ros.finish_report(report, args.output, node, start, 0 if report["ok"] else 1)
    except KeyboardInterrupt:
        report["error"] = "interrupted"
        return pursuit_ros.finish_report(report, args.output, node, start, 1)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
