#!/usr/bin/env python3
"""Evaluates a launch file's node list without ros2launch: PyPI has neither `launch` nor
`launch_ros`, so minimal stand-ins for the parts a launch file of this project uses
(LaunchDescription, DeclareLaunchArgument, OpaqueFunction, LaunchConfiguration, Node) record
what it declares. Each --arg NAME=VALUE overrides a declared default, as `ros2 launch ... NAME:=VALUE`
would. Prints {"arguments": {...}, "nodes": [{"package", "executable", "name", "namespace",
"arguments"}]}. Starts no DDS participant (the launch file runs `world --print-agents` only).

Exit status: 0; 1 when the launch file fails; 2 on bad arguments.
"""

import argparse
import importlib.util
import json
import sys
import types


def install_stand_ins():
    launch = types.ModuleType("launch")
    actions = types.ModuleType("launch.actions")
    substitutions = types.ModuleType("launch.substitutions")
    launch_ros = types.ModuleType("launch_ros")
    ros_actions = types.ModuleType("launch_ros.actions")

    class LaunchDescription:
        def __init__(self, entities=()):
            self.entities = list(entities)

    class DeclareLaunchArgument:
        def __init__(self, name, default_value=None, description=""):
            self.name, self.default_value, self.description = name, default_value, description

    class OpaqueFunction:
        def __init__(self, function, args=None, kwargs=None):
            self.function, self.args, self.kwargs = function, args or [], kwargs or {}

    class LaunchConfiguration:
        def __init__(self, name, default=None):
            self.name, self.default = name, default

        def perform(self, context):
            return context.launch_configurations[self.name]

    class Node:
        def __init__(self, *, package=None, executable=None, name=None, namespace=None,
                     arguments=None, parameters=None, output=None, **extra):
            self.fields = {"package": package, "executable": executable, "name": name,
                           "namespace": namespace, "arguments": list(arguments or []),
                           "parameters": parameters, "output": output, "extra": sorted(extra)}

    launch.LaunchDescription = LaunchDescription
    actions.DeclareLaunchArgument = DeclareLaunchArgument
    actions.OpaqueFunction = OpaqueFunction
    substitutions.LaunchConfiguration = LaunchConfiguration
    ros_actions.Node = Node
    launch.actions, launch.substitutions, launch_ros.actions = actions, substitutions, ros_actions
    sys.modules.update({"launch": launch, "launch.actions": actions,
                        "launch.substitutions": substitutions, "launch_ros": launch_ros,
                        "launch_ros.actions": ros_actions})
    return DeclareLaunchArgument, OpaqueFunction, Node


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("launch_file")
    p.add_argument("--arg", action="append", default=[], metavar="NAME=VALUE")
    args = p.parse_args(argv)
    declare, opaque, node = install_stand_ins()
    spec = importlib.util.spec_from_file_location("launch_under_test", args.launch_file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    configurations = {e.name: e.default_value for e in description.entities if isinstance(e, declare)}
    for a in args.arg:
        name, sep, value = a.partition("=")
        if not sep:
            print(f"launch_check.py: --arg {a}: expected NAME=VALUE", file=sys.stderr)
            return 2
        if name not in configurations:
            print(f"launch_check.py: the launch file declares no argument {name}", file=sys.stderr)
            return 2
        configurations[name] = value
    context = types.SimpleNamespace(launch_configurations=configurations)
    nodes = []
    for e in description.entities:
        if isinstance(e, opaque):
            nodes += [n.fields for n in e.function(context, *e.args, **e.kwargs) if isinstance(n, node)]
        elif isinstance(e, node):
            nodes.append(e.fields)
    json.dump({"arguments": configurations, "nodes": nodes}, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
