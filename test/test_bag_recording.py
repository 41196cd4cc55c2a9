"""The recorder's core without ROS: which topics it records, and the /tf it writes from what it records."""

import json
import math
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from hoap3_walk.bag.errors import BagWriteError
from hoap3_walk.bag.qos import TF_STATIC_QOS, QosProfile
from hoap3_walk.bag.recording import (
    RECORDER_PARAMETERS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    RecordedTf,
    Recording,
    TfSources,
    TopicChoice,
    compression_of,
    default_output,
    open_writer,
    recorded_tf,
    tf_generator,
)
from hoap3_walk.bag.writer import BagWriter
from hoap3_walk.model.joints import JOINT_NAMES
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import parse_urdf
from hoap3_walk.resources import urdf_path


def choice(**changes) -> TopicChoice:
    settings = dict(selected=set(), excluded=set(), include_hidden=False, writes_tf=True, is_hidden=lambda n: "/_" in n)
    return TopicChoice(**{**settings, **changes})


def test_every_topic_but_excluded_hidden_and_its_own_tf_is_recorded_once():
    topics = choice(excluded={"/camera"})
    assert topics.wanted("/joint_states") and not topics.wanted("/camera") and not topics.wanted("/_hidden/x")
    assert (
        topics.reason_to_ignore("/tf", ["tf2_msgs/msg/TFMessage"]) == "the recorder writes it itself from joint_states"
    )
    assert topics.reason_to_ignore("/odd", ["a/msg/A", "b/msg/B"]) == "it has 2 types (a/msg/A, b/msg/B)"
    assert topics.reason_to_ignore("/joint_states", ["sensor_msgs/msg/JointState"]) is None
    topics.recording.add("/joint_states")
    assert not topics.wanted("/joint_states")  # subscribed once
    assert topics.ignore("/odd", "it has 2 types") == "not recording /odd: it has 2 types"
    assert not topics.wanted("/odd")  # for good
    assert choice(writes_tf=False).reason_to_ignore("/tf", ["tf2_msgs/msg/TFMessage"]) is None
    assert choice(include_hidden=True).wanted("/_hidden/x")
    selected = choice(selected={"/clock"})
    assert selected.wanted("/clock") and not selected.wanted("/joint_states")


@pytest.fixture
def robot_tf():
    return RecordedTf(tf_generator(RobotModel.from_urdf(urdf_path())))


def test_tf_static_comes_once_before_the_first_tf_and_every_joint_states_makes_a_tf(robot_tf):
    first = robot_tf.on_joint_states(list(JOINT_NAMES), [0.1] * 21, (5, 0))
    assert [w.topic for w in first] == [TF_STATIC_TOPIC, TF_TOPIC]
    assert {t.parent for t in first[0].transforms} >= {"map"}  # map -> odom among the fixed ones
    assert all(t.stamp == (5, 0) for w in first for t in w.transforms)
    second = robot_tf.on_joint_states(list(JOINT_NAMES), [0.2] * 21, (5, 10))
    assert [w.topic for w in second] == [TF_TOPIC] and len(second[0].transforms) == len(first[1].transforms)
    pose = robot_tf.on_robot_pose("map", (1.0, 2.0, 0.25), (0.0, 0.0, 0.0, 1.0), (5, 20))
    assert [w.topic for w in pose] == [TF_TOPIC] and pose[0].transforms[0].parent == "odom"


def test_bad_joint_states_and_poses_make_no_tf_and_say_why_once_a_period(robot_tf):
    assert robot_tf.on_joint_states(list(JOINT_NAMES), [math.nan] * 21, (1, 0))[0].topic == TF_STATIC_TOPIC
    assert robot_tf.on_robot_pose("odom", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (1, 0)) == []
    assert robot_tf.on_robot_pose("map", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (1, 0)) == []
    keys = [key for key, _, _ in robot_tf.take_warnings()]
    assert keys == ["joint_states", "pose", "pose"] and robot_tf.take_warnings() == []
    robot_tf.on_joint_states(["no_such_joint"], [0.0], (1, 1))
    assert [(key, period) for key, _, period in robot_tf.take_warnings()] == [("unknown", 60.0)]


def make(text: str):
    model = RobotModel(parse_urdf(text, "robot_description"))
    return tf_generator(model), model.urdf.name


def test_a_new_description_brings_its_model_and_tf_static_again_and_a_bad_one_keeps_the_old(robot_tf):
    urdf = Path(urdf_path()).read_text()
    robot_tf.on_joint_states(list(JOINT_NAMES), [0.1] * 21, (1, 0))
    assert robot_tf.on_description(urdf, make).startswith("/tf now from robot_description (robot ")
    assert robot_tf.on_description(urdf, make) is None  # the same text: nothing to do
    again = robot_tf.on_joint_states(list(JOINT_NAMES), [0.1] * 21, (2, 0))
    assert again[0].topic == TF_STATIC_TOPIC
    before = robot_tf.generator
    assert robot_tf.on_description("<robot", make) is None and robot_tf.generator is before
    assert [key for key, _, _ in robot_tf.take_warnings()] == ["description"]


def test_the_parameters_are_fixed_for_the_recording_and_compression_is_checked():
    assert all(spec.fixed_because for spec in RECORDER_PARAMETERS if spec.name != "drain_period")
    assert {spec.name for spec in RECORDER_PARAMETERS if spec.string_array} == {"topics", "exclude"}
    assert (compression_of("auto"), compression_of("lz4"), compression_of("none")) == (None, "lz4", "")
    with pytest.raises(ValueError, match="not one of auto, lz4, zstd, none"):
        compression_of("gzip")


# -- the recording: a file, its topics as discovery finds them, the messages and their /tf ------------------

RECORDER_DEFAULTS = {spec.name: spec.default for spec in RECORDER_PARAMETERS}
STRING = "std_msgs/msg/String"
SOURCES = TfSources("/joint_states", "/tracking/robot_pose", "/robot_description")
S = 1_000_000_000  # ns


def encoded(*values) -> bytes:
    """A test's /tf source message: its plain values as JSON, standing for the CDR bytes (no ROS here)."""
    return json.dumps(values[0] if len(values) == 1 else values).encode()


def decoded(kind: str, data: bytes):
    """The plain values of an `encoded` message, as the node's decoder gives them (stamps as tuples)."""
    values = json.loads(data)
    return values if kind == "description" else (*values[:-1], tuple(values[-1]))


def recording(tmp_path, tf: bool = True, writer: BagWriter | None = None, **choices) -> Recording:
    writer = writer or open_writer({**RECORDER_DEFAULTS, "output": str(tmp_path / "rec.mcap")})
    robot = RecordedTf(tf_generator(RobotModel.from_urdf(urdf_path()))) if tf else None
    return Recording(writer, robot, choice(writes_tf=tf, **choices), SOURCES, decoded)


def offered(name: str) -> tuple[list[QosProfile], str]:
    """Every topic has one publisher but /later (none yet) and /latched (transient local)."""
    if name == "/later":
        return [], ""
    return [TF_STATIC_QOS if name == "/latched" else QosProfile()], "RIHS01_ab"


def load_class(type_name: str):
    if type_name.startswith("missing_msgs/"):
        raise ImportError(f"No module named {type_name.split('/')[0]!r}")
    return object  # the class is the node's business; a plain object stands for it


def test_the_default_output_is_a_run_folder_named_after_the_local_time():
    path = default_output(0.0)
    assert path.name == "run.mcap" and path.parent.parent == Path("runs") and len(path.parent.name) == 15
    assert path.parent.name == time.strftime("%Y%m%d-%H%M%S", time.localtime(0.0))


def test_the_file_follows_the_parameters_and_a_bad_one_is_refused(tmp_path):
    writer = open_writer({**RECORDER_DEFAULTS, "output": str(tmp_path / "a.mcap"), "compression": "none"})
    assert writer.path == tmp_path / "a.mcap" and writer.compression == "" and writer.flush_period == 0.5
    writer.close()
    with pytest.raises(BagWriteError, match="the file exists"):
        open_writer({**RECORDER_DEFAULTS, "output": str(tmp_path / "a.mcap")})
    open_writer({**RECORDER_DEFAULTS, "output": str(tmp_path / "a.mcap"), "overwrite": True}).close()
    with pytest.raises(ValueError, match="compression 'gzip'"):
        open_writer({**RECORDER_DEFAULTS, "output": str(tmp_path / "b.mcap"), "compression": "gzip"})


def test_the_tf_model_is_the_packaged_robot_or_a_missing_urdf_says_why(tmp_path):
    robot, problem = recorded_tf("")
    assert robot is not None and problem is None and "r_knee" in robot.generator.joint_names
    robot, problem = recorded_tf(str(tmp_path / "none.urdf"))
    assert robot is None and problem.startswith("no /tf: cannot load the robot model: ") and "none.urdf" in problem


def test_discovery_adds_the_topics_with_a_publisher_and_ignores_the_rest_for_good_with_the_reason(tmp_path):
    rec = recording(tmp_path)
    graph = [
        ("/chatter", [STRING]),
        ("/tf", ["tf2_msgs/msg/TFMessage"]),
        ("/later", [STRING]),
        ("/odd", [STRING, "std_msgs/msg/Bool"]),
        ("/gone", ["missing_msgs/msg/Thing"]),
        ("/nodef", ["std_msgs/msg/NoSuchType"]),
        ("/latched", [STRING]),
    ]
    out = rec.discover(graph, offered, load_class)
    assert [(t.name, t.type) for t in out.topics] == [("/chatter", STRING), ("/latched", STRING)]
    assert out.topics[1].offered == [TF_STATIC_QOS] and out.failed is None
    levels = [level for level, _ in out.lines]
    assert levels == ["info", "warning", "warning", "warning", "warning", "info"]  # in the graph's order
    assert out.lines[0] == ("info", f"recording /chatter [{STRING}]")
    assert out.lines[1] == ("warning", "not recording /tf: the recorder writes it itself from joint_states")
    assert out.lines[3][1].startswith("not recording /gone: its type missing_msgs/msg/Thing is not installed (")
    assert out.lines[4][1].startswith("not recording /nodef: ")
    assert rec.writer.topics["/chatter"].type_hash == "RIHS01_ab" and "/later" not in rec.writer.topics
    # looked at again: nothing new, nothing said again (what was ignored stays ignored)
    again = rec.discover(graph, lambda name: ([QosProfile()], ""), load_class)
    assert [t.name for t in again.topics] == ["/later"] and again.lines == [("info", f"recording /later [{STRING}]")]


def test_each_message_is_written_at_its_dds_times_and_the_wall_clock_when_they_are_missing(tmp_path):
    rec = recording(tmp_path, tf=False)
    rec.discover([("/chatter", [STRING])], offered, load_class)
    info = {"received_timestamp": 5 * S, "source_timestamp": 4 * S, "publication_sequence_number": 7}
    assert rec.on_message("/chatter", b"\x00\x01\x00\x00one", info, 9 * S, 0.0).lines == []
    rec.on_message("/chatter", b"\x00\x01\x00\x00two", {}, 9 * S, 0.0)
    rec.on_message("/chatter", b"\x00\x01\x00\x00three", {"received_timestamp": 10 * S}, 11 * S, 0.0)
    status, out = rec.close()
    assert status == 0 and out.lines == [("info", f"wrote 3 messages on 1 topics to {rec.writer.path}")]
    with open(rec.writer.path, "rb") as stream:
        times = [(m.log_time, m.publish_time, m.sequence) for _, _, m in make_reader(stream).iter_messages()]
    assert times == [(5 * S, 4 * S, 7), (9 * S, 9 * S, 0), (10 * S, 10 * S, 0)]


def test_joint_states_and_poses_make_tf_and_bad_ones_are_said_once_a_period(tmp_path):
    rec = recording(tmp_path)
    rec.discover([("/joint_states", ["sensor_msgs/msg/JointState"])], offered, load_class)
    joints = encoded(list(JOINT_NAMES), [0.1] * 21, (3, 0))
    assert rec.on_message("/joint_states", joints, {"received_timestamp": 3 * S}, 0, 0.0).lines == []
    assert rec.writer.topics[TF_STATIC_TOPIC].count == 1 and rec.writer.topics[TF_TOPIC].count == 1
    bad = encoded(list(JOINT_NAMES), [math.nan] * 21, (4, 0))
    warnings = [rec.on_message("/joint_states", bad, {}, 4 * S, wall).lines for wall in (10.0, 12.0, 15.0)]
    assert [len(lines) for lines in warnings] == [1, 0, 1]  # once per 5 s of wall time
    assert warnings[0][0][1].startswith("no /tf for a joint_states message: ")
    assert rec.writer.topics[TF_TOPIC].count == 1 and rec.writer.topics["/joint_states"].count == 4


def test_a_new_robot_description_is_said_and_makes_tf_static_again(tmp_path):
    rec = recording(tmp_path)
    rec.discover([("/joint_states", ["sensor_msgs/msg/JointState"])], offered, load_class)
    rec.discover([("/robot_description", [STRING])], offered, load_class)
    joints = encoded(list(JOINT_NAMES), [0.1] * 21, (3, 0))
    rec.on_message("/joint_states", joints, {}, 3 * S, 0.0)
    urdf = encoded(Path(urdf_path()).read_text())
    (line,) = rec.on_message("/robot_description", urdf, {}, 4 * S, 0.0).lines
    assert line[0] == "info" and line[1].startswith("/tf now from robot_description (robot ")
    rec.on_message("/joint_states", joints, {}, 5 * S, 0.0)
    assert rec.writer.topics[TF_STATIC_TOPIC].count == 2  # the fixed joints of the new model
    # other topics are never decoded: a /chatter of bytes that are no JSON is just written
    rec.discover([("/chatter", [STRING])], offered, load_class)
    assert rec.on_message("/chatter", b"\xff\xfe", {}, 6 * S, 0.0).lines == []


def test_a_write_error_ends_the_recording_once_and_the_close_says_the_file_has_no_footer():
    wall = [0.0]
    writer = BagWriter("/dev/full", overwrite=True, flush_period=0.1, clock=lambda: wall[0])
    rec = recording(None, tf=False, writer=writer)
    rec.discover([("/chatter", [STRING])], offered, load_class)
    wall[0] = 1.0  # the next write flushes: the disk is full
    out = rec.on_message("/chatter", b"\x00\x01\x00\x00" + bytes(100), {}, 1 * S, 1.0)
    assert isinstance(out.failed, BagWriteError) and rec.error is out.failed
    assert out.lines == [("error", f"recording stopped: {out.failed}")] and "No space left" in out.lines[0][1]
    assert rec.on_message("/chatter", b"\x00", {}, 2 * S, 2.0).lines == []  # nothing more is written or said
    assert rec.tick().lines == [] and rec.discover([("/other", [STRING])], offered, load_class).topics == []
    status, closing = rec.close()
    assert status == 1 and closing.failed is None
    assert closing.lines == [
        (
            "error",
            "recording failed after 1 messages on 1 topics to /dev/full; the file has no footer: its complete "
            "chunks can be read as a truncated file",
        )
    ]
