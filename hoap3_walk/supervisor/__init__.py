"""Bringing the whole graph up as separate processes and down again, without ROS's launch.

`process` supervises child processes (process groups, prefixed output, SIGINT → SIGTERM → SIGKILL),
`graph` knows the graph's executables and builds their `--ros-args` command lines. `hoap3-walk up`
and `launch/hoap3_walk.launch.py` both take their node list from `graph`.
"""

from hoap3_walk.supervisor.graph import GRAPH_NODES, node_command
from hoap3_walk.supervisor.process import ChildSpec, Supervisor

__all__ = ["GRAPH_NODES", "ChildSpec", "Supervisor", "node_command"]
