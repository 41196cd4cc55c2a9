"""The recorder node's behaviour without ROS: its parameters, which topics it records, and its /tf.

`TopicChoice` decides, topic by topic, whether one the graph shows is recorded, ignored for good (with
the reason) or looked at again later. `RecordedTf` turns the recorded joint_states, tracked poses and
robot_description into the /tf and /tf_static messages the recorder writes beside them (one /tf_static
before the first /tf, again after a new model).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from hoap3_walk.bag.tf import TfGenerator, Transform
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.parameter_spec import ParameterSpec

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
