"""The ROS node the inspecting verbs (`topic`, `param`) use: ros2cli's direct node, without its daemon.

With the PyPI wheels there is no ros2cli daemon to keep the graph known, so each command discovers it:
the node spins in a thread of its own for `--spin-time` seconds before it looks (ros2cli's `DirectNode`
does the same with its default of 0.5 s; 1 s here, for loaded machines), and then on until it sees another
node and what it sees of the graph (nodes and topics) stayed the same for `SETTLE` s, at most `MAX_SETTLE`
s more (a busy machine's discovery has taken more than a second here). Its teardown has the nodes' stop
deadline (`nodes.run.STOP_DEADLINE`): a command is gone within it even if the middleware's teardown hangs.
"""

from __future__ import annotations

import argparse
import contextlib
import threading
import time
from collections.abc import Iterator
from typing import Any

DEFAULT_SPIN_TIME = 1.0
SETTLE = 0.8  # s the graph must look the same
MAX_SETTLE = 5.0  # s of settling at most


def add_node_arguments(parser: argparse.ArgumentParser) -> None:
    """ros2cli's `--spin-time` and `-s/--use-sim-time`."""
    parser.add_argument(
        "--spin-time",
        type=float,
        default=DEFAULT_SPIN_TIME,
        metavar="S",
        help=f"seconds to wait for discovery (default {DEFAULT_SPIN_TIME:g})",
    )
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="enable ROS simulation time")


@contextlib.contextmanager
def cli_node(name: str, args: argparse.Namespace, namespace: str = "", discover: bool = True) -> Iterator[Any]:
    """A node (in `namespace`) spinning in a thread, torn down at the end.

    `discover`: first `--spin-time` of discovery and until the graph it sees settles, for the verbs that list
    it. A verb about one named node or topic passes False and waits for that one itself (bounded), which is
    seconds sooner on a graph that is there.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from hoap3_walk.nodes.run import teardown_deadline

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # Ctrl-C stays Python's KeyboardInterrupt
    node = Node(
        f"{name}_{threading.get_native_id()}",
        namespace=namespace,
        start_parameter_services=False,
        parameter_overrides=[Parameter("use_sim_time", value=bool(getattr(args, "use_sim_time", False)))],
    )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        if discover:
            time.sleep(max(0.0, getattr(args, "spin_time", DEFAULT_SPIN_TIME)))  # as ros2cli's direct node
            settle(node)
        yield node
    finally:
        with teardown_deadline():  # the middleware's teardown can deadlock (README, "Known issues")
            executor.shutdown(timeout_sec=1.0)
            thread.join(timeout=2.0)  # the spin loop has ended before the node goes
            node.destroy_node()
            rclpy.try_shutdown()


def settle(node, quiet: float = SETTLE, limit: float = MAX_SETTLE) -> None:
    """Wait until the nodes and topics `node` sees stayed the same for `quiet` s (at most `limit` s)."""

    def seen() -> tuple:  # nodes, and each topic's publishers and subscribers (endpoints come after nodes)
        topics = [n for n, _ in node.get_topic_names_and_types()]
        return (
            sorted(node.get_node_names_and_namespaces()),
            sorted((n, node.count_publishers(n), node.count_subscribers(n)) for n in topics),
        )

    def others(view: tuple) -> bool:  # hidden nodes (the test session's anchor, a daemon) do not count
        return any(name != node.get_name() and not name.startswith("_") for name, _ in view[0])

    deadline = time.monotonic() + limit
    last, since = seen(), time.monotonic()
    while time.monotonic() < deadline and (time.monotonic() - since < quiet or not others(last)):
        time.sleep(0.05)
        now = seen()
        if now != last:
            last, since = now, time.monotonic()


def wait_for(condition, timeout: float, period: float = 0.05) -> bool:
    """Poll `condition()` until true or `timeout` (s) passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(period)
    return bool(condition())


def absolute_name(name: str) -> str:
    """A node or topic name with its leading slash, as ros2cli's get_absolute_node_name."""
    return name if name.startswith("/") else f"/{name}"
