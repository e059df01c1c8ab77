"""Shared pieces of the rclpy helpers: the topic table, QoS, names, and message <-> JSON.

The topic table is tests/ros/topics.json, which a Rust test (msgs/tests/topics_table.rs) keeps
equal to pursuit_msgs::topics::ALL, so these helpers subscribe with the QoS the nodes offer.
Everything here runs inside the virtualenv built by launch_scripts/setup_ros_env.sh.
"""

import array
import importlib
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
TOPICS_FILE = os.path.join(HERE, "topics.json")
PACKAGE = "pursuit_msgs"


def fail(message, code=2):
    """Exits with a message on stderr: the helpers report bad input instead of a traceback."""
    print(f"{os.path.basename(sys.argv[0])}: {message}", file=sys.stderr)
    sys.exit(code)


def load_topics():
    with open(TOPICS_FILE, encoding="utf-8") as f:
        return json.load(f)


def resolve(namespace, name):
    """The fully qualified name of `name` under `namespace`, as ROS resolves relative names."""
    if name.startswith("/"):
        return name
    namespace = "/" + namespace.strip("/") if namespace and namespace.strip("/") else ""
    return f"{namespace}/{name}"


def split_node_name(full):
    """'/ns/sub/node' -> ('/ns/sub', 'node'); 'node' -> ('/', 'node')."""
    full = full if full.startswith("/") else "/" + full
    namespace, _, name = full.rpartition("/")
    return namespace or "/", name


def join_node_name(namespace, name):
    return f"{namespace.rstrip('/')}/{name}"


def qos_profile(topic):
    """The rclpy QoS that matches a topic-table entry (a transient-local reader needs a
    transient-local writer, so durability must be copied, not defaulted)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliability = {
        "reliable": ReliabilityPolicy.RELIABLE,
        "best_effort": ReliabilityPolicy.BEST_EFFORT,
    }[topic["reliability"]]
    durability = {
        "volatile": DurabilityPolicy.VOLATILE,
        "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
    }[topic["durability"]]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=topic["depth"],
        reliability=reliability,
        durability=durability,
    )


def message_class(type_name):
    """The Python class of `Name`, `pursuit_msgs/Name` or `pursuit_msgs/msg/Name`."""
    parts = type_name.split("/")
    package, name = (PACKAGE, parts[0]) if len(parts) == 1 else (parts[0], parts[-1])
    module = importlib.import_module(f"{package}.msg")
    try:
        return getattr(module, name)
    except AttributeError:
        fail(f"no message type {package}/msg/{name}")


def package_message_classes():
    """Every message class of pursuit_msgs, by bare name."""
    module = importlib.import_module(f"{PACKAGE}.msg")
    return {
        name: cls
        for name, cls in vars(module).items()
        if isinstance(cls, type) and hasattr(cls, "get_fields_and_field_types")
    }


def to_jsonable(value):
    """A message (or field value) as plain JSON data: unbounded arrays arrive as array.array
    (or numpy arrays for some types), nested messages as objects."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: to_jsonable(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, (array.array, list, tuple)):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, bytes):
        return list(value)
    return value


def _nested_class(field_type):
    """The class of a nested message field type such as 'pursuit_msgs/GridCell' or
    'sequence<pursuit_msgs/AgentPose>', or None for primitives."""
    inner = field_type
    if inner.startswith("sequence<") and inner.endswith(">"):
        inner = inner[len("sequence<") : -1]
    if "/" not in inner:
        return None
    return message_class(inner)


def from_jsonable(cls, data):
    """Builds a message of class `cls` from JSON data as to_jsonable makes it. Unknown or
    missing keys are errors, so a sample cannot silently leave a field at its default."""
    fields = cls.get_fields_and_field_types()
    if set(data) != set(fields):
        fail(
            f"{cls.__name__}: sample keys {sorted(data)} differ from fields {sorted(fields)}"
        )
    msg = cls()
    for name, field_type in fields.items():
        nested = _nested_class(field_type)
        value = data[name]
        if nested is not None:
            if field_type.startswith("sequence<"):
                value = [from_jsonable(nested, v) for v in value]
            else:
                value = from_jsonable(nested, value)
        setattr(msg, name, value)
    return msg


def wait_until(node, predicate, timeout, period=0.05):
    """Spins `node` until predicate() is true or `timeout` seconds pass; returns the last
    predicate value. The graph is refreshed by discovery traffic, so this must keep spinning."""
    import rclpy

    deadline = time.monotonic() + timeout
    while True:
        result = predicate()
        if result or time.monotonic() >= deadline:
            return result
        rclpy.spin_once(node, timeout_sec=period)


def write_json(report, output):
    text = json.dumps(report, indent=2, sort_keys=True)
    if output and output != "-":
        with open(output, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    else:
        print(text)


def call_service(node, client, request, timeout):
    """Calls a service and waits for its answer: the response, or None when the service is not
    there or does not answer within `timeout` seconds."""
    import rclpy

    if not client.wait_for_service(timeout_sec=timeout):
        return None
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    return future.result() if future.done() else None


def finish_report(report, output, node, start, code):
    """Writes `report` with its elapsed time, takes `node` and rclpy down, returns `code`."""
    import rclpy

    report["elapsed_s"] = round(time.monotonic() - start, 3)
    write_json(report, output)
    node.destroy_node()
    rclpy.try_shutdown()
    return code
