"""Starts one episode's nodes, one process each (the paper's shape): the world, the organizer,
pursuer_0 .. pursuer_{P-1}, evader_0 .. evader_{E-1} and, with viz:=true, the visualizer.

    ros2 launch pursuit paper.launch.py                        # the paper's setup (33 + 9)
    ros2 launch pursuit paper.launch.py scenario:=/path/small.toml case:=AGRMF seed:=3 viz:=true

Arguments: scenario (a TOML file; default the installed scenarios/paper.toml), case and seed
(default: the scenario's), namespace (default none), viz, result and trace (the world's output
files), join_timeout_s. The agent counts come from the scenario itself (`world --print-agents`,
the same validation the nodes apply), so every node loads the same scenario, case and seed, as
an episode requires (docs/RUNNING.md). Run it inside a network namespace, or with
ROS_LOCALHOST_ONLY=1, as the nodes' own launcher does.
"""

import os
import subprocess

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "pursuit"


def _share_dir():
    try:
        from ament_index_python.packages import get_package_share_directory

        return get_package_share_directory(PACKAGE)
    except Exception:  # not installed: the repository's own files
        return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _bin_dir():
    from ament_index_python.packages import get_package_prefix

    return os.path.join(get_package_prefix(PACKAGE), "lib", PACKAGE)


def agent_counts(scenario, bin_dir=None):
    """(pursuers, evaders) of `scenario`, as the world binary reads them."""
    world = os.path.join(bin_dir or _bin_dir(), "world")
    out = subprocess.run(
        [world, "--print-agents"] + (["--scenario", scenario] if scenario else []),
        check=True, capture_output=True, text=True,
    ).stdout.split()
    return int(out[0]), int(out[1])


def node_specs(scenario, pursuers, evaders, case="", seed="", viz=False,
               result="", trace="", join_timeout_s=""):
    """Every node of the episode as (executable, node name, arguments), in start order."""
    common = []
    if scenario:
        common += ["--scenario", scenario]
    if case:
        common += ["--case", case]
    if seed != "":
        common += ["--seed", str(seed)]
    if join_timeout_s != "":
        common += ["--join-timeout-s", str(join_timeout_s)]
    world = list(common)
    if result:
        world += ["--result", result]
    if trace:
        world += ["--trace", trace]
    specs = []
    if viz:
        specs.append(("visualizer", "visualizer", list(common)))
    specs.append(("world", "world", world))
    specs.append(("organizer", "organizer", list(common)))
    specs += [("pursuer", f"pursuer_{i}", common + ["--id", str(i)]) for i in range(pursuers)]
    specs += [("evader", f"evader_{i}", common + ["--id", str(i)]) for i in range(evaders)]
    return specs


def _nodes(context, *args, **kwargs):
    get = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    scenario = get("scenario")
    pursuers, evaders = agent_counts(scenario, get("bin_dir") or None)
    specs = node_specs(
        scenario, pursuers, evaders, case=get("case"), seed=get("seed"),
        viz=get("viz").lower() in ("true", "1", "yes"),
        result=get("result"), trace=get("trace"), join_timeout_s=get("join_timeout_s"),
    )
    return [
        Node(package=PACKAGE, executable=exe, name=name, namespace=get("namespace") or None,
             arguments=arguments, output="screen")
        for exe, name, arguments in specs
    ]


def generate_launch_description():
    default_scenario = os.path.join(_share_dir(), "scenarios", "paper.toml")
    arguments = [
        ("scenario", default_scenario, "scenario file (TOML)"),
        ("case", "", "AGR, AGRMF, SOFM+AGRMF, KMEANS+AGRMF or DBSCAN+AGRMF (default: the scenario's)"),
        ("seed", "", "episode seed (default: the scenario's)"),
        ("namespace", "", "ROS namespace of every node"),
        ("viz", "false", "also start the visualizer"),
        ("result", "", "the world's result file (JSON)"),
        ("trace", "", "the world's trace file (JSON lines)"),
        ("join_timeout_s", "", "how long the nodes wait for each other"),
        ("bin_dir", "", "where the world binary is (default: the installed package's)"),
    ]
    return LaunchDescription(
        [DeclareLaunchArgument(n, default_value=d, description=h) for n, d, h in arguments]
        + [OpaqueFunction(function=_nodes)]
    )
