"""Start the hoap3_walk graph on a full ROS 2 install: `ros2 launch hoap3_walk hoap3_walk.launch.py`.

The same nodes as `hoap3-walk up` (the list is `hoap3_walk.supervisor.graph.GRAPH_NODES`), each its own
process with the package's `config/hoap3_walk.yaml`; nodes of that list that are not installed are
skipped with a note. Ctrl-C stops them all (ros2 launch sends SIGINT, then SIGTERM, then SIGKILL).

Arguments:
    params_file:=FILE   parameter file for every node (default: the package's config/hoap3_walk.yaml)
    namespace:=NS       run the graph under a namespace (default: none)
    nodes:=a,b,c        start only these (default: every installed node of the graph)
    record:=true        also start the recorder (recording is opt-in, as `hoap3-walk up --record`)
    foxglove:=true      also start foxglove_bridge, the live view (`hoap3-walk up --foxglove`)

`launch` and `launch_ros` come with a full ROS 2 install (they are not on PyPI); without them,
`hoap3-walk up` does the same.

"""

from __future__ import annotations

import os
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hoap3_walk.supervisor.graph import GRAPH_NODES, OPTIONAL_NODES, TERMINAL_NODES
from launch import LaunchDescription

PACKAGE = "hoap3_walk"


def installed(name: str) -> bool:
    """Whether `ros2 run hoap3_walk NAME` would find an executable."""
    path = Path(get_package_prefix(PACKAGE)) / "lib" / PACKAGE / name
    return path.is_file() and os.access(path, os.X_OK)


def node_actions(context, *_args, **_kwargs) -> list:
    """One Node action per chosen, installed executable, plus a note for each one skipped."""
    params_file = LaunchConfiguration("params_file").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context)
    requested = [n.strip() for n in LaunchConfiguration("nodes").perform(context).split(",") if n.strip()]
    actions = []
    if requested:
        refused = [n for n in requested if n in TERMINAL_NODES or not installed(n)]
        if refused:
            raise RuntimeError(
                f"nodes:={','.join(requested)}: {', '.join(refused)} cannot be launched "
                "(not installed, or needs a terminal of its own)"
            )
        names = requested
    else:
        names = [n for n in GRAPH_NODES if installed(n)]
        skipped = [n for n in GRAPH_NODES if n not in names]
        if skipped:
            actions.append(LogInfo(msg=f"skipping {', '.join(skipped)}: not installed"))
    for flag, name in OPTIONAL_NODES.items():
        if LaunchConfiguration(flag).perform(context).strip().lower() in ("true", "1", "yes") and name not in names:
            if not installed(name):
                raise RuntimeError(f"{flag}:=true: {name} is not installed")
            names = [*names, name]
    for name in names:
        where = {"namespace": namespace} if namespace else {}  # no namespace: keep launch's own (ROS_NAMESPACE)
        actions.append(
            Node(package=PACKAGE, executable=name, name=name, parameters=[params_file], output="screen", **where)
        )
    return actions


def generate_launch_description() -> LaunchDescription:
    """The launch arguments and the nodes."""
    default_params = str(Path(get_package_share_directory(PACKAGE)) / "config" / "hoap3_walk.yaml")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=default_params, description="ROS parameter file for every node"
            ),
            DeclareLaunchArgument("namespace", default_value="", description="namespace of the whole graph"),
            DeclareLaunchArgument(
                "nodes", default_value="", description="comma-separated nodes to start (default: the installed graph)"
            ),
            DeclareLaunchArgument("record", default_value="false", description="also start the recorder"),
            DeclareLaunchArgument(
                "foxglove", default_value="false", description="also start foxglove_bridge (ws://localhost:8765)"
            ),
            OpaqueFunction(function=node_actions),
        ]
    )
