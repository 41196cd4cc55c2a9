"""`recorder`: record the topics of the graph, as the bytes came off the wire, into a rosbag2 MCAP file.

Every topic (or the `topics` chosen, minus `exclude`) is subscribed raw (`raw=True`: the CDR bytes the
publisher sent; `serialize_message` would add bytes) with the QoS its publishers offer: reliable if they
all are, transient local if they all are (so a late-joining recorder still gets `robot_description`),
as rosbag2 adapts. New topics are found by polling `get_topic_names_and_types()` every
`discovery_period`. The file is written by `hoap3_walk.bag.writer.BagWriter` (see there: chunks flushed
every `flush_period`, the rosbag2 metadata record at close).

Times: log time = the DDS reception time and publish time = the DDS source timestamp of each message
(the `received_timestamp` / `source_timestamp` of rclpy's message info), both on the wall clock, as
`ros2 bag record` does by default. Simulated time is in the recorded `/clock` and in the header stamps.

It also writes `/tf` and `/tf_static` (tf2_msgs/TFMessage, which cannot be published live: there is no
tf2_msgs wheel) so that Foxglove can draw the robot from `robot_description`: each `joint_states`
message becomes one `/tf` message of every movable joint (forward kinematics of
`hoap3_walk.model.kinematics.RobotModel`, the packaged URDF or the recorded `robot_description`), each
`tracking/robot_pose` (in `map`) becomes `odom -> base_link`, and the fixed joints plus an identity
`map -> odom` go to `/tf_static` (transient local, depth 1). Their stamps are the source messages'
header stamps; their log and publish times those of the source message.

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
from pathlib import Path
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from hoap3_walk.bag.errors import BagError, BagWriteError, SchemaError
from hoap3_walk.bag.qos import TF_QOS, TF_STATIC_QOS
from hoap3_walk.bag.recording import (
    RECORDER_PARAMETERS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    RecordedTf,
    TfWrite,
    TopicChoice,
    compression_of,
    tf_generator,
)
from hoap3_walk.bag.schema import TF_MESSAGE_DEFINITION, MessageDefinitions
from hoap3_walk.bag.tf import TF_TYPE, TfGenerator, encode_tf_message
from hoap3_walk.bag.writer import BagWriter
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import UrdfError, parse_urdf
from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.qos import message_class, request_qos, to_core_qos
from hoap3_walk.nodes.run import START_ERRORS, run
from hoap3_walk.progress import counter
from hoap3_walk.resources import urdf_path
from hoap3_walk.throttle import LogThrottle


def default_output(now: float | None = None) -> Path:
    """runs/<local time YYYYmmdd-HHMMSS>/run.mcap, relative to the working directory."""
    return Path("runs") / time.strftime("%Y%m%d-%H%M%S", time.localtime(now)) / "run.mcap"


def _stamp(header: Any) -> tuple[int, int]:
    return (int(header.stamp.sec), int(header.stamp.nanosec))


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
        self.joint_states_topic = self.resolve_topic_name("joint_states")
        self.pose_topic = self.resolve_topic_name("tracking/robot_pose")
        self.description_topic = self.resolve_topic_name("robot_description")
        compression = compression_of(values["compression"])  # ValueError: the node does not start
        definitions = MessageDefinitions(extra={TF_TYPE: TF_MESSAGE_DEFINITION})
        self.writer = BagWriter(
            values["output"] or default_output(),
            definitions=definitions,
            flush_period=values["flush_period"],
            compression=compression,
            overwrite=values["overwrite"],
        )
        self.failed: Future = Future()
        self.error: BagError | None = None
        self._recorded: dict[str, Any] = {}
        self._throttle = LogThrottle(period=5.0)
        self._tf = self._load_model(values["urdf"]) if values["tf"] else None
        if self._tf is not None:
            self.writer.add_topic(TF_TOPIC, TF_TYPE, [TF_QOS])
            self.writer.add_topic(TF_STATIC_TOPIC, TF_TYPE, [TF_STATIC_QOS])
        self.choice = TopicChoice(
            selected=self._names(values["topics"]),
            excluded=self._names(values["exclude"]),
            include_hidden=values["include_hidden"],
            writes_tf=self._tf is not None,
            is_hidden=topic_or_service_is_hidden,
        )
        self._undrained = DrainedGroup()
        self.create_timer(values["discovery_period"], self._discover)
        self.create_timer(min(values["flush_period"], 0.25), self._tick)
        self.create_timer(values["drain_period"], self._drain, clock=Clock(clock_type=ClockType.STEADY_TIME))
        publish_diagnostics(self, self.writer.health)
        self.get_logger().info(f"recording to {self.writer.path} ({self.writer.compression or 'no'} compression)")
        self._bar = counter(desc="recorded", enabled=True) if values["progress"] else None
        self._discover()

    # -- set-up helpers ----------------------------------------------------------------------------
    def _names(self, names: list[str] | None) -> set[str]:
        return {self.resolve_topic_name(n) for n in names or [] if n}

    def _load_model(self, urdf: str) -> RecordedTf | None:
        try:
            model = RobotModel.from_urdf(urdf or urdf_path())
        except (UrdfError, OSError) as error:
            self.get_logger().error(f"no /tf: cannot load the robot model: {error}")
            return None
        return RecordedTf(tf_generator(model))

    def _model_of_description(self, text: str) -> tuple[TfGenerator, str]:
        model = RobotModel(parse_urdf(text, self.description_topic))
        return tf_generator(model), model.urdf.name

    # -- discovery ------------------------------------------------------------------------------------
    def _discover(self) -> None:
        if self.error is not None:
            return
        for name, types in self.get_topic_names_and_types():
            if not self.choice.wanted(name):
                continue
            reason = self.choice.reason_to_ignore(name, types)
            if reason:
                self.get_logger().warning(self.choice.ignore(name, reason))
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far: look again later
            try:
                cls = message_class(types[0])
                offered = [to_core_qos(p.qos_profile) for p in publishers]
                self.writer.add_topic(name, types[0], offered, str(publishers[0].topic_type_hash))
            except (ImportError, AttributeError) as error:
                self.get_logger().warning(self.choice.ignore(name, f"its type {types[0]} is not installed ({error})"))
                continue
            except SchemaError as error:
                self.get_logger().warning(self.choice.ignore(name, str(error)))
                continue
            except BagWriteError as error:
                self._fail(error)
                return
            self.choice.recording.add(name)
            self._recorded[name] = self.create_subscription(
                cls,
                name,
                functools.partial(self._on_message, name),
                request_qos(offered, self.queue_depth),
                raw=True,
                callback_group=self._undrained,
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
            )
            self.get_logger().info(f"recording {name} [{types[0]}]")

    # -- recording -----------------------------------------------------------------------------------
    def _on_message(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        if self.error is not None:
            return
        log_time = info.get("received_timestamp") or time.time_ns()
        publish_time = info.get("source_timestamp") or log_time
        try:
            self.writer.write(topic, data, log_time, publish_time, info.get("publication_sequence_number") or 0)
            if self._tf is not None:
                for write in self._tf_writes(topic, data):
                    self.writer.write(write.topic, encode_tf_message(write.transforms), log_time, publish_time)
                for key, text, period in self._tf.take_warnings():  # bad input must not flood the log
                    if self._throttle.admit(key, time.monotonic(), period):
                        self.get_logger().warning(text)
        except BagWriteError as error:
            self._fail(error)

    def _tf_writes(self, topic: str, data: bytes) -> list[TfWrite]:
        """The /tf and /tf_static messages a recorded message makes (deserialized only for these topics)."""
        assert self._tf is not None
        if topic == self.joint_states_topic:
            joints = deserialize_message(data, JointState)
            return self._tf.on_joint_states(joints.name, joints.position, _stamp(joints.header))
        if topic == self.pose_topic:
            pose = deserialize_message(data, PoseStamped)
            p, q = pose.pose.position, pose.pose.orientation
            return self._tf.on_robot_pose(
                pose.header.frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), _stamp(pose.header)
            )
        if topic == self.description_topic:
            line = self._tf.on_description(deserialize_message(data, String).data, self._model_of_description)
            if line:
                self.get_logger().info(line)
        return []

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
        if self.error is None:
            try:
                self.writer.tick()
            except BagWriteError as error:
                self._fail(error)
        if self._bar is not None:
            self._bar.n = sum(t.count for t in self.writer.topics.values())
            self._bar.set_postfix_str(f"{len(self.writer.topics)} topics", refresh=False)
            self._bar.refresh()

    def _fail(self, error: BagWriteError) -> None:
        """Stop recording on a write error (full disk...): one clear message, then the node ends."""
        if self.error is None:
            self.error = error
            self.get_logger().error(f"recording stopped: {error}")
            self.failed.set_result(error)

    def close(self) -> int:
        """Write what the subscriptions still hold, finish the file (metadata, summary, footer).

        Returns the exit status: 0, or 1 after an error. The last drain takes what arrived since the
        previous one (up to `drain_period`, more under load): a Ctrl-C must not lose what was received.
        """
        if not self.writer.closed:
            if self.error is None:
                self._drain()
            try:
                self.writer.close()
            except BagWriteError as error:
                if self.error is None:
                    self.error = error
                    self._final_logger().error(f"cannot finish the recording: {error}")
        if self._bar is not None:
            self._bar.close()
        counts = {name: t.count for name, t in self.writer.topics.items()}
        summary = f"{sum(counts.values())} messages on {len(counts)} topics to {self.writer.path}"
        if self.error is None:
            self._final_logger().info(f"wrote {summary}")
            return 0
        self._final_logger().error(
            f"recording failed after {summary}; the file has no footer: its complete "
            "chunks can be read as a truncated file"
        )
        return 1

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
