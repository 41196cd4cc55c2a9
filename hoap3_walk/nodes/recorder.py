"""`recorder`: record the topics of the graph, as the bytes came off the wire, into a rosbag2 MCAP file.

Every topic (or the `topics` chosen, minus `exclude`) is subscribed raw (`raw=True`: the CDR bytes the
publisher sent; `serialize_message` would add bytes) with the QoS its publishers offer: reliable if they
all are, transient local if they all are (so a late-joining recorder still gets `robot_description`),
as rosbag2 adapts. New topics are found by polling `get_topic_names_and_types()` every
`discovery_period`. The file is written by `hoap3_walk.bag.writer.BagWriter` (see there: chunks flushed
every `flush_period`, the rosbag2 metadata record at close).

Log and publish times are the DDS reception and source times, on the wall clock, as `ros2 bag record`
does by default; simulated time is in the recorded `/clock` and in the header stamps. The recorder also
writes `/tf` and `/tf_static` from `joint_states`, `tracking/robot_pose` and `robot_description`, so that
Foxglove can draw the robot. Both, with what it records and how a write error ends it:
`hoap3_walk.bag.recording.Recording`, which this node wires to the graph.

The recorded subscriptions are not waited on by the executor: every `drain_period` (steady clock) the
recorder takes whatever each one holds, message info included (DDS times and sequence numbers). The
executor's wake-up per message cost some 300 µs of Python at the walking graph's 1,600 messages/s (half a
core); draining costs a take call per message. (rclpy's EventsExecutor, which the other nodes use, drops
the message info.)

SIGINT and SIGTERM end the recording with a complete file, the messages the subscriptions hold at that
moment drained into it first. An unwritable output or a full disk is logged as one clear error and the
process exits with status 1.
"""

from __future__ import annotations

import functools
import sys
import time
from typing import Any

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from hoap3_walk.bag.errors import BagError
from hoap3_walk.bag.recording import (
    RECORDER_PARAMETERS,
    Recording,
    RecordingOut,
    TfSources,
    TopicChoice,
    open_writer,
    recorded_tf,
)
from hoap3_walk.nodes.convert import tf_source_of
from hoap3_walk.nodes.diagnostics import log_in_order, publish_diagnostics
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.qos import message_class, publisher_offers, request_qos
from hoap3_walk.nodes.run import START_ERRORS, run
from hoap3_walk.progress import counter


class DrainedGroup(CallbackGroup):
    """The callback group of the recorded subscriptions: the executor never takes them, `_drain` does."""

    def can_execute(self, entity: Any) -> bool:
        """Never: the executor leaves these subscriptions out of its wait set."""
        return False

    def beginning_execution(self, entity: Any) -> bool:
        """Never starts a callback."""
        return False

    def ending_execution(self, entity: Any) -> None:
        """Nothing to end."""


class Recorder(Node):
    """Records topics into one MCAP file and adds /tf and /tf_static from joint_states and the tracked pose."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        values = declare_all(self, RECORDER_PARAMETERS)
        self.queue_depth = values["queue_depth"]
        writer = open_writer(values)  # ValueError for a bad compression, BagError: the node does not start
        self.failed: Future = Future()
        self._recorded: dict[str, Any] = {}
        tf, problem = recorded_tf(values["urdf"]) if values["tf"] else (None, None)
        if problem:
            self.get_logger().error(problem)
        choice = TopicChoice(
            selected=self._names(values["topics"]),
            excluded=self._names(values["exclude"]),
            include_hidden=values["include_hidden"],
            writes_tf=tf is not None,
            is_hidden=topic_or_service_is_hidden,
        )
        names = (self.resolve_topic_name(n) for n in ("joint_states", "tracking/robot_pose", "robot_description"))
        self.recording = Recording(writer, tf, choice, TfSources(*names), tf_source_of)
        self._undrained = DrainedGroup()
        self.create_timer(values["discovery_period"], self._discover)
        self.create_timer(min(values["flush_period"], 0.25), self._tick)
        self.create_timer(values["drain_period"], self._drain, clock=Clock(clock_type=ClockType.STEADY_TIME))
        publish_diagnostics(self, writer.health)
        self.get_logger().info(f"recording to {writer.path} ({writer.compression or 'no'} compression)")
        self._bar = counter(desc="recorded", enabled=True) if values["progress"] else None
        self._discover()

    def _names(self, names: list[str] | None) -> set[str]:
        return {self.resolve_topic_name(n) for n in names or [] if n}

    def _act(self, out: RecordingOut, logger: Any = None) -> None:
        """Log the lines of `out` in order (on `logger`, default the node's); a write error ends the node."""
        log_in_order(logger or self.get_logger(), out.lines)
        if out.failed is not None:
            self.failed.set_result(out.failed)

    # -- discovery ------------------------------------------------------------------------------------
    def _discover(self) -> None:
        """Subscribe to the topics to record that appeared (see `Recording.discover`)."""
        out = self.recording.discover(
            self.get_topic_names_and_types(), functools.partial(publisher_offers, self), message_class
        )
        for topic in out.topics:
            self._recorded[topic.name] = self.create_subscription(
                topic.cls,
                topic.name,
                functools.partial(self._on_message, topic.name),
                request_qos(topic.offered, self.queue_depth),
                raw=True,
                callback_group=self._undrained,
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
            )
        self._act(out)

    # -- recording -----------------------------------------------------------------------------------
    def _on_message(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        self._act(self.recording.on_message(topic, data, info, time.time_ns(), time.monotonic()))

    def _drain(self) -> None:
        """Take every message waiting in the recorded subscriptions, with its info, and write it."""
        for name, subscription in list(self._recorded.items()):
            for _ in range(self.queue_depth):  # at most a full queue per turn: the other topics get theirs
                if not self.context.ok():
                    return  # shutting down (Ctrl-C): a take now would find the middleware gone
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    break
                self._on_message(name, *taken)

    def _tick(self) -> None:
        self._act(self.recording.tick())
        if self._bar is not None:
            writer = self.recording.writer
            self._bar.n = writer.message_count
            self._bar.set_postfix_str(f"{len(writer.topics)} topics", refresh=False)
            self._bar.refresh()

    def close(self) -> int:
        """Write what the subscriptions still hold, finish the file (metadata, summary, footer).

        Returns the exit status: 0, or 1 after an error. The last drain takes what arrived since the
        previous one (up to `drain_period`, more under load): a Ctrl-C must not lose what was received.
        """
        if not self.recording.writer.closed and self.recording.error is None:
            self._drain()
        status, out = self.recording.close()
        if self._bar is not None:
            self._bar.close()
        self._act(out, self._final_logger())
        return status

    def _final_logger(self) -> Any:
        """The node's logger, or after shutdown (SIGTERM) a console-only one: /rosout is gone by then."""
        return self.get_logger() if self.context.ok() else rclpy.logging.get_logger("recorder_shutdown")


def main(args: list[str] | None = None, parameter_overrides: list[Parameter] | None = None) -> int:
    """Run the recorder until Ctrl-C, SIGTERM or a write error; exit status 1 on an error."""
    return run(
        lambda: Recorder(parameter_overrides=parameter_overrides or []),
        args,
        name="recorder",
        until=lambda node: node.failed,
        kinds=("single",),  # the EventsExecutor drops message info
        finish=Recorder.close,
        errors=(BagError, *START_ERRORS, NameValidationException),
    )


if __name__ == "__main__":
    sys.exit(main())
