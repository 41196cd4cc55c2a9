"""`/diagnostics` for every node: its core's health once a second, as diagnostic_updater publishes it."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from hoap3_walk.diagnostics import PERIOD, Health

TOPIC = "/diagnostics"  # absolute: the aggregator and rqt_robot_monitor read it whatever the namespace
HARDWARE_ID = "hoap3_sim"


def status_message(node_name: str, health: Health) -> DiagnosticStatus:
    """`health` as one DiagnosticStatus named after the node."""
    return DiagnosticStatus(
        level=bytes([int(health.level)]),
        name=node_name,
        message=health.message,
        hardware_id=HARDWARE_ID,
        values=[KeyValue(key=key, value=value) for key, value in health.values.items()],
    )


def publish_diagnostics(node: Node, health: Callable[[], Health]) -> None:
    """Publish `health()` on /diagnostics every `PERIOD` s of wall time (stamped in the node's time)."""
    publisher = node.create_publisher(DiagnosticArray, TOPIC, 10)
    name = node.get_fully_qualified_name().lstrip("/")

    def publish() -> None:
        message = DiagnosticArray(status=[status_message(name, health())])
        message.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(message)

    # A steady timer: a node whose simulated clock stopped must still say how it is.
    node.create_timer(PERIOD, publish, clock=Clock(clock_type=ClockType.STEADY_TIME))


def log_lines(node: Node, out: object) -> None:
    """Log a core output's `infos`, `warnings` and `errors` (those it has), in that order."""
    logger = node.get_logger()
    for line in getattr(out, "infos", ()):
        logger.info(line)
    for line in getattr(out, "warnings", ()):
        logger.warning(line)
    for line in getattr(out, "errors", ()):
        logger.error(line)


def log_in_order(logger: Any, lines: Iterable[tuple[str, str]]) -> None:
    """Log (level, text) lines in their order; level "info", "warning" or "error".

    One call site per level: rclpy refuses a call site whose severity changes from one call to the next.
    """
    for level, line in lines:
        if level == "info":
            logger.info(line)
        elif level == "warning":
            logger.warning(line)
        else:
            logger.error(line)
