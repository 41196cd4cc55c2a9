"""The recorder node's behaviour without ROS: its parameters, which topics it records, its /tf, the file.

`TopicChoice` decides, topic by topic, whether one the graph shows is recorded, ignored for good (with
the reason) or looked at again later. `RecordedTf` turns the recorded joint_states, tracked poses and
robot_description into the /tf and /tf_static messages the recorder writes beside them (one /tf_static
before the first /tf, again after a new model). `Recording` is the recorder's whole file on top of
them: the topics it adds as discovery finds them, every message written, the first write error that
ends the recording, and what to log; the node subscribes, takes the messages and logs what it returns.

Times: log time = the DDS reception time and publish time = the DDS source timestamp of each message
(the `received_timestamp` / `source_timestamp` of rclpy's message info), both on the wall clock, as
`ros2 bag record` does by default. Simulated time is in the recorded `/clock` and in the header stamps.

/tf (tf2_msgs/TFMessage, which cannot be published live: there is no tf2_msgs wheel) and /tf_static are
written so that Foxglove can draw the robot from `robot_description`: each `joint_states` message
becomes one `/tf` message of every movable joint (forward kinematics of
`hoap3_walk.model.kinematics.RobotModel`, the packaged URDF or the recorded `robot_description`), each
`tracking/robot_pose` (in `map`) becomes `odom -> base_link`, and the fixed joints plus an identity
`map -> odom` go to `/tf_static` (transient local, depth 1). Their stamps are the source messages'
header stamps; their log and publish times those of the source message.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hoap3_walk.bag.errors import BagError, BagWriteError, SchemaError
from hoap3_walk.bag.qos import TF_QOS, TF_STATIC_QOS, QosProfile
from hoap3_walk.bag.schema import TF_MESSAGE_DEFINITION, MessageDefinitions
from hoap3_walk.bag.tf import TF_TYPE, TfGenerator, Transform, encode_tf_message
from hoap3_walk.bag.writer import BagWriter
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import UrdfError, parse_urdf
from hoap3_walk.parameter_spec import ParameterSpec
from hoap3_walk.resources import urdf_path
from hoap3_walk.throttle import LogThrottle

RECORDING = "read at the start, it holds for the whole recording"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
COMPRESSIONS = ("auto", "lz4", "zstd", "none")


_for_the_recording = functools.partial(ParameterSpec.fixed_at_start, RECORDING)  # read once at the start

RECORDER_PARAMETERS: tuple[ParameterSpec, ...] = (
    _for_the_recording("output", "", "MCAP file to write; empty: runs/<timestamp>/run.mcap"),
    _for_the_recording("topics", None, "topics to record (relative names are in the node's namespace); empty: all"),
    _for_the_recording("exclude", None, "topics never to record"),
    _for_the_recording("include_hidden", False, "also record hidden topics (a name part starting with _)"),
    _for_the_recording("discovery_period", 0.5, "s between looks for new topics", 0.05, 10.0),
    _for_the_recording("flush_period", 0.5, "s between flushes to disk: the most a killed recorder loses", 0.05, 5.0),
    _for_the_recording(
        "queue_depth",
        1000,
        "subscription queue depth (messages): 1000, 5 s of a 200 Hz topic for a recorder that stalls (after a "
        "stall the 200 Hz /clock overflowed 100)",
        1,
        10000,
    ),
    _for_the_recording(
        "compression", "auto", "chunk compression: auto (lz4 if installed, else zstd, else none), lz4, zstd or none"
    ),
    _for_the_recording("tf", True, "write /tf and /tf_static from joint_states, the model and the tracked pose"),
    _for_the_recording("urdf", "", "URDF for /tf until robot_description arrives; empty: the packaged HOAP-3"),
    _for_the_recording("overwrite", False, "replace an existing output file"),
    _for_the_recording("progress", False, "show a counter of the messages written on the terminal (hoap3-walk record)"),
    ParameterSpec(
        "drain_period", 0.01, "s (steady clock) between takes of every recorded subscription's queue", 0.001, 0.1, True
    ),
)


def tf_generator(model: RobotModel) -> TfGenerator:
    """The /tf of a robot model: its fixed joints go to /tf_static."""
    fixed = {j.child for j in model.joints.values() if j.kind == "fixed"}
    return TfGenerator(model.joint_transforms, fixed, root=model.root, joint_names=model.joint_names)


def compression_of(name: str) -> str | None:
    """The writer's compression for parameter value `name` (None: the best installed); ValueError if unknown."""
    if name not in COMPRESSIONS:
        raise ValueError(f"compression {name!r} is not one of {', '.join(COMPRESSIONS)}")
    return None if name == "auto" else name.replace("none", "")


@dataclass
class TopicChoice:
    """Which of the graph's topics are recorded: `selected` (empty: all) minus `excluded`, hidden ones on demand."""

    selected: set[str]
    excluded: set[str]
    include_hidden: bool
    writes_tf: bool  # the recorder writes /tf and /tf_static itself: the graph's are not recorded
    is_hidden: Callable[[str], bool]
    recording: set[str] = field(default_factory=set)
    ignored: dict[str, str] = field(default_factory=dict)  # name -> why, for good

    def wanted(self, name: str) -> bool:
        """Whether topic `name` is one to record that is not recorded nor ignored yet."""
        if name in self.recording or name in self.ignored or name in self.excluded:
            return False
        if self.selected and name not in self.selected:
            return False
        return self.include_hidden or not self.is_hidden(name)

    def reason_to_ignore(self, name: str, types: Sequence[str]) -> str | None:
        """Why a wanted topic is never recorded (None: record it once it has a publisher)."""
        if self.writes_tf and name in (TF_TOPIC, TF_STATIC_TOPIC):
            return "the recorder writes it itself from joint_states"
        if len(types) != 1:
            return f"it has {len(types)} types ({', '.join(types)})"
        return None

    def ignore(self, name: str, reason: str) -> str:
        """Ignore `name` for good; the line to log."""
        self.ignored[name] = reason
        return f"not recording {name}: {reason}"


@dataclass
class TfWrite:
    """A /tf or /tf_static message to write (its times: those of the source message)."""

    topic: str
    transforms: list[Transform]


@dataclass
class RecordedTf:
    """The /tf of the recorded graph; `make_generator` turns a model (the URDF's) into a TfGenerator."""

    generator: TfGenerator
    static_written: bool = False
    description: str = ""
    warnings: list[tuple[str, str, float]] = field(default_factory=list)  # (key, text, period s) since taken

    def _with_static(self, stamp: tuple[int, int], transforms: list[Transform]) -> list[TfWrite]:
        out = []
        if not self.static_written:
            out.append(TfWrite(TF_STATIC_TOPIC, self.generator.static_transforms(stamp)))
            self.static_written = True
        if transforms:
            out.append(TfWrite(TF_TOPIC, transforms))
        return [w for w in out if w.transforms]

    def on_joint_states(
        self, names: Sequence[str], positions: Sequence[float], stamp: tuple[int, int]
    ) -> list[TfWrite]:
        """/tf of every movable joint for one joint_states message (and /tf_static before the first)."""
        try:
            transforms = self.generator.joint_state(list(names), list(positions), stamp)
        except ValueError as error:
            self.warnings.append(("joint_states", f"no /tf for a joint_states message: {error}", 5.0))
            return self._with_static(stamp, [])
        if self.generator.unknown_joints:
            unknown = ", ".join(sorted(self.generator.unknown_joints))
            self.warnings.append(("unknown", f"joint_states names joints the model does not have: {unknown}", 60.0))
        return self._with_static(stamp, transforms)

    def on_robot_pose(
        self, frame_id: str, position: Sequence[float], orientation: Sequence[float], stamp: tuple[int, int]
    ) -> list[TfWrite]:
        """Odom -> base_link for one tracked pose (and /tf_static before the first /tf)."""
        try:
            transform = self.generator.robot_pose(frame_id, tuple(position), tuple(orientation), stamp)
        except ValueError as error:
            self.warnings.append(("pose", f"no odom -> base_link for a robot pose: {error}", 5.0))
            return []
        return self._with_static(transform.stamp, [transform])

    def on_description(self, text: str, make_generator: Callable[[str], tuple[TfGenerator, str]]) -> str | None:
        """A robot_description: /tf from its model from now on; the line to log when it changed the model.

        `make_generator(text)` gives the model's TfGenerator and the robot's name, or ValueError (a URDF
        that cannot be read: the previous model is kept, a warning says why).
        """
        if text == self.description:
            return None
        self.description = text
        try:
            generator, robot = make_generator(text)
        except ValueError as error:
            self.warnings.append(("description", f"keeping the previous model for /tf: {error}", 5.0))
            return None
        generator.positions.update(self.generator.positions)
        self.generator, self.static_written = generator, False  # the fixed joints may have changed
        return f"/tf now from robot_description (robot {robot!r})"

    def take_warnings(self) -> list[tuple[str, str, float]]:
        """The warnings since the last call (key, text, period s: log each key at most once a period)."""
        taken, self.warnings = self.warnings, []
        return taken


def default_output(now: float | None = None) -> Path:
    """runs/<local time YYYYmmdd-HHMMSS>/run.mcap, relative to the working directory."""
    return Path("runs") / time.strftime("%Y%m%d-%H%M%S", time.localtime(now)) / "run.mcap"


def open_writer(values: dict[str, Any]) -> BagWriter:
    """The recording's file by the recorder's parameter values (`output`, `flush_period`, `compression`, ...).

    ValueError for an unknown compression; BagWriteError for an output that cannot be written.
    """
    return BagWriter(
        values["output"] or default_output(),
        definitions=MessageDefinitions(extra={TF_TYPE: TF_MESSAGE_DEFINITION}),
        flush_period=values["flush_period"],
        compression=compression_of(values["compression"]),
        overwrite=values["overwrite"],
    )


def recorded_tf(urdf: str) -> tuple[RecordedTf | None, str | None]:
    """The /tf of the robot model of `urdf` (empty: the packaged HOAP-3), or (None, the error to log)."""
    try:
        model = RobotModel.from_urdf(urdf or urdf_path())
    except (UrdfError, OSError) as error:
        return None, f"no /tf: cannot load the robot model: {error}"
    return RecordedTf(tf_generator(model)), None


@dataclass(frozen=True)
class TfSources:
    """The recorded topics /tf is made from (resolved names), and the kind of input each gives."""

    joint_states: str
    robot_pose: str
    description: str

    def kind(self, topic: str) -> str | None:
        """The input `topic` gives /tf: joint_states, robot_pose or description; None when it gives none."""
        kinds = {self.joint_states: "joint_states", self.robot_pose: "robot_pose", self.description: "description"}
        return kinds.get(topic)


@dataclass(frozen=True)
class NewTopic:
    """A topic discovery added to the file: the node subscribes to it with a QoS matching `offered`."""

    name: str
    type: str
    cls: Any  # its message class
    offered: list[QosProfile]


@dataclass
class RecordingOut:
    """What a call asks the node to do: log `lines` ((level, text), in order), subscribe to `topics`.

    `failed`: the write error that has just ended the recording (said once).
    """

    lines: list[tuple[str, str]] = field(default_factory=list)  # level: "info", "warning" or "error"
    topics: list[NewTopic] = field(default_factory=list)
    failed: BagError | None = None


class Recording:
    """One recording: `writer`'s file, its topics chosen by `choice`, /tf by `tf` (None: no /tf).

    `decode(kind, data)` turns the CDR bytes of a /tf source (`TfSources.kind`) into plain values: for
    "joint_states" (names, positions (rad), stamp (sec, nanosec)), for "robot_pose" (frame_id, position
    (m), orientation quaternion (x, y, z, w), stamp), for "description" the URDF text. A write error
    (full disk...) ends the recording: nothing more is written, and `close` says so.
    """

    TF_WARNING_PERIOD = 5.0  # s (wall) between two lines of one /tf warning, unless it says its own

    def __init__(
        self,
        writer: BagWriter,
        tf: RecordedTf | None,
        choice: TopicChoice,
        sources: TfSources,
        decode: Callable[[str, bytes], Any],
    ) -> None:
        self.writer, self.tf, self.choice, self.sources, self.decode = writer, tf, choice, sources, decode
        self.error: BagError | None = None
        self.throttle = LogThrottle(period=self.TF_WARNING_PERIOD)  # bad input must not flood the log
        if tf is not None:
            writer.add_topic(TF_TOPIC, TF_TYPE, [TF_QOS])
            writer.add_topic(TF_STATIC_TOPIC, TF_TYPE, [TF_STATIC_QOS])

    def discover(
        self,
        graph: Iterable[tuple[str, Sequence[str]]],
        offers: Callable[[str], tuple[list[QosProfile], str]],
        load_class: Callable[[str], Any],
    ) -> RecordingOut:
        """Add the topics of `graph` ((name, types)) that are to be recorded and have a publisher now.

        `offers(name)`: the QoS its publishers offer and the type hash of the first (none: look again
        later); `load_class(type)`: its message class (ImportError or AttributeError: not installed, the
        topic is ignored for good, as one with a bad schema is). A write error ends the recording.
        """
        out = RecordingOut()
        if self.error is not None:
            return out
        for name, types in graph:
            if not self.choice.wanted(name):
                continue
            reason = self.choice.reason_to_ignore(name, types)
            if reason:
                out.lines.append(("warning", self.choice.ignore(name, reason)))
                continue
            offered, type_hash = offers(name)
            if not offered:
                continue  # only subscribers so far: look again later
            try:
                cls = load_class(types[0])
                self.writer.add_topic(name, types[0], offered, type_hash)
            except (ImportError, AttributeError) as error:
                out.lines.append(
                    ("warning", self.choice.ignore(name, f"its type {types[0]} is not installed ({error})"))
                )
                continue
            except SchemaError as error:
                out.lines.append(("warning", self.choice.ignore(name, str(error))))
                continue
            except BagWriteError as error:
                self._fail(error, out)
                return out
            self.choice.recording.add(name)
            out.topics.append(NewTopic(name, types[0], cls, offered))
            out.lines.append(("info", f"recording {name} [{types[0]}]"))
        return out

    def on_message(self, topic: str, data: bytes, info: Mapping[str, Any], now_ns: int, wall: float) -> RecordingOut:
        """Write a recorded message (its CDR `data`, rclpy's message `info`) and the /tf it makes.

        Log time: `received_timestamp` (ns; `now_ns`, the wall clock, when missing); publish time:
        `source_timestamp` (else the log time); sequence: `publication_sequence_number`. /tf warnings are
        rate-limited on the wall time `wall` (s).
        """
        out = RecordingOut()
        if self.error is not None:
            return out
        log_time = info.get("received_timestamp") or now_ns
        publish_time = info.get("source_timestamp") or log_time
        try:
            self.writer.write(topic, data, log_time, publish_time, info.get("publication_sequence_number") or 0)
            if self.tf is not None:
                for write in self._tf_writes(self.tf, topic, data, out):
                    self.writer.write(write.topic, encode_tf_message(write.transforms), log_time, publish_time)
                for key, text, period in self.tf.take_warnings():
                    if self.throttle.admit(key, wall, period):
                        out.lines.append(("warning", text))
        except BagWriteError as error:
            self._fail(error, out)
        return out

    def _tf_writes(self, tf: RecordedTf, topic: str, data: bytes, out: RecordingOut) -> list[TfWrite]:
        """The /tf and /tf_static messages a recorded message makes (decoded only for the /tf sources)."""
        kind = self.sources.kind(topic)
        if kind == "joint_states":
            names, positions, stamp = self.decode(kind, data)
            return tf.on_joint_states(names, positions, stamp)
        if kind == "robot_pose":
            frame_id, position, orientation, stamp = self.decode(kind, data)
            return tf.on_robot_pose(frame_id, position, orientation, stamp)
        if kind == "description":
            line = tf.on_description(self.decode(kind, data), self._model_of_description)
            if line:
                out.lines.append(("info", line))
        return []

    def _model_of_description(self, text: str) -> tuple[TfGenerator, str]:
        model = RobotModel(parse_urdf(text, self.sources.description))
        return tf_generator(model), model.urdf.name

    def tick(self) -> RecordingOut:
        """The periodic look at the file: flush when due (see `BagWriter.tick`)."""
        out = RecordingOut()
        if self.error is None:
            try:
                self.writer.tick()
            except BagWriteError as error:
                self._fail(error, out)
        return out

    def _fail(self, error: BagWriteError, out: RecordingOut) -> None:
        """Stop recording on a write error (full disk...): one clear message, and the node ends."""
        if self.error is None:
            self.error = error
            out.lines.append(("error", f"recording stopped: {error}"))
            out.failed = error

    def close(self) -> tuple[int, RecordingOut]:
        """Finish the file (metadata, summary, footer); the exit status (0, or 1 after an error) and the summary.

        After a write error the file is left without a footer: its complete chunks read as a truncated file.
        """
        out = RecordingOut()
        if not self.writer.closed:
            try:
                self.writer.close()
            except BagWriteError as error:
                if self.error is None:
                    self.error = error
                    out.lines.append(("error", f"cannot finish the recording: {error}"))
        counts = {name: t.count for name, t in self.writer.topics.items()}
        summary = f"{sum(counts.values())} messages on {len(counts)} topics to {self.writer.path}"
        if self.error is None:
            out.lines.append(("info", f"wrote {summary}"))
            return 0, out
        out.lines.append(
            (
                "error",
                f"recording failed after {summary}; the file has no footer: its complete "
                "chunks can be read as a truncated file",
            )
        )
        return 1, out
