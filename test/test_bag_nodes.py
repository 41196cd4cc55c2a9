"""recorder and player over real DDS: counts, rosbags, QoS, /tf, SIGINT/SIGTERM/SIGKILL, bad files.

The recorder and the player run as their own processes (as `ros2 run` starts them). The short tests
(a few seconds each) publish and listen in the test process. The walk tests record the walking graph
(robot_sim, interpolator, gait_generator and balance_controller, each its own process, on sim time)
while this process drives it with cmd_vel at 0.05 m/s for 20 s of simulated time: every message of
every topic published in a window well inside the recording is in the file, the file reads back whole
with rosbags, the periodic streams have no gaps, and a second recorder killed (SIGKILL) after 10 s of
walking leaves the first 9 s readable.
"""

import functools
import itertools
import math
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from types import SimpleNamespace
from typing import NamedTuple

import pytest
import rclpy
from conftest import NodeProcess, wait_for, wait_until
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, Twist, Vector3Stamped, WrenchStamped
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log, ParameterEvent
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, Float64, Header, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hoap3_walk.bag.reader import BagReader
from hoap3_walk.bag.schema import SEPARATOR
from hoap3_walk.bag.tf import decode_tf_message
from hoap3_walk.bench import record
from hoap3_walk.interfaces import convert
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.resources import urdf_path
from hoap3_walk_msgs.msg import DataLog, FootPressure, GaitState, ObstacleArray, PostureTarget, VelocityEnvelope

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
MODEL = RobotModel.from_urdf(urdf_path())
TOPICS = ("/chatter", "/joint_states", "/tracking/robot_pose")


def run_module(module: str, *args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )


def start_recorder(output: Path, *params: str) -> subprocess.Popen:
    ros_args = ["--ros-args", "-p", f"output:={output}", "-p", "discovery_period:=0.1"]
    for param in params:
        ros_args += ["-p", param]
    return run_module("hoap3_walk.nodes.recorder", *ros_args)


def finish(process: subprocess.Popen, sig: int | None = signal.SIGINT, timeout: float = 20.0) -> tuple[int, str]:
    if sig is not None:
        process.send_signal(sig)
    try:
        _, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        _, err = process.communicate()
        pytest.fail(f"process did not end: {err}")
    return process.returncode, err


def recorded_counts(path: Path) -> dict[str, int]:
    """Topic message counts of a file being written (its flushed part)."""
    try:
        reader = BagReader(path, allow_truncated=True)
    except Exception:  # not created yet, or caught between two writes of the header
        return {}
    return {name: info.message_count for name, info in reader.topics.items()}


SENT_HISTORY = 1000  # messages a test publisher keeps for its readers


class Graph:
    """Publishers of a small graph in the test process: chatter, joint_states, robot pose, robot_description."""

    def __init__(self, context: rclpy.Context) -> None:
        self.node = rclpy.create_node("bag_test_graph", context=context)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.description = self.node.create_publisher(String, "robot_description", latched)
        # A reliable writer keeps only its history depth for a reader that falls behind: with 10, a recorder
        # starved for 0.1 s on a loaded machine lost /chatter messages of the 100 Hz rounds. The tests count
        # every message, so the writers keep all they send (a few hundred at most).
        depth = SENT_HISTORY
        self.publishers = {
            "/chatter": self.node.create_publisher(String, "chatter", depth),
            "/joint_states": self.node.create_publisher(JointState, "joint_states", depth),
            "/tracking/robot_pose": self.node.create_publisher(PoseStamped, "tracking/robot_pose", depth),
        }
        self.sent: dict[str, list[tuple[float, object]]] = {t: [] for t in TOPICS}
        self.index = 0
        # Readers there before this test's recorder: the session's participant keeps those of a process an
        # earlier test killed until their lease ends, and the publishers match them too.
        self.earlier = {t: self.readers(t) for t in self.publishers}

    def readers(self, topic: str) -> set[bytes]:
        """The GIDs of the readers of `topic` in the graph."""
        return {bytes(info.endpoint_gid) for info in self.node.get_subscriptions_info_by_topic(topic)}

    def publish_description(self) -> None:
        self.description.publish(String(data=urdf_path().read_text()))

    def matched(self, topic: str) -> bool:
        """Whether a reader that came after this graph (the recorder) is in the graph and matched."""
        earlier = self.earlier[topic]
        return bool(self.readers(topic) - earlier) and self.publishers[topic].get_subscription_count() > len(earlier)

    def wait_matched(self, timeout: float = 20.0, topics=None) -> None:
        wait_for(lambda: all(self.matched(t) for t in topics or self.publishers), timeout, "the recorder to subscribe")

    def publish_round(self) -> None:
        i = self.index
        self.index += 1
        now = time.monotonic()
        chatter = String(data=f"message {i}")
        joints = JointState(name=MODEL.joint_names, position=[0.001 * i] * len(MODEL.joint_names))
        joints.header.stamp.sec, joints.header.stamp.nanosec = divmod(10_000_000 * i, 1_000_000_000)
        pose = PoseStamped()
        pose.header.frame_id = "map"
        pose.header.stamp = joints.header.stamp
        pose.pose.position.x = 0.01 * i
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(0.005 * i), math.cos(0.005 * i)
        for topic, message in (("/chatter", chatter), ("/joint_states", joints), ("/tracking/robot_pose", pose)):
            self.publishers[topic].publish(message)
            self.sent[topic].append((now, message))

    def publish_for(self, seconds: float, period: float = 0.01) -> None:
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            self.publish_round()
            time.sleep(period)  # the publishing rate, 100 Hz

    def wait_recorded(self, path, topics=None) -> None:
        """Until the recorder wrote every message sent (on `topics`, default all). Not acknowledgements: the
        session's participant still counts the readers of a process killed by an earlier test until their
        lease ends, and would wait for them."""
        want = {t: len(m) for t, m in self.sent.items() if topics is None or t in topics}
        wait_for(
            lambda: all(recorded_counts(path).get(t) == n for t, n in want.items()),
            20.0,
            "the recorder to write every message",
        )


@pytest.fixture(scope="module")
def context(ros):
    """The session's context (conftest's `ros`): a context of its own would destroy its DDS participant."""
    from rclpy.utilities import get_default_context

    return get_default_context()


@pytest.fixture(scope="module")
def recording(context, tmp_path_factory):
    """A 2 s recording of the test graph, ended with SIGINT. Returns (path, graph, recorder stderr)."""
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    graph = Graph(context)
    graph.publish_description()  # before the recorder exists: it must still get it (transient local)
    recorder = start_recorder(path)
    try:
        graph.wait_matched()
        graph.publish_for(2.0)
        graph.wait_recorded(path)
    finally:
        status, err = finish(recorder, signal.SIGINT)
        graph.node.destroy_node()  # the replay test must hear only the player (robot_description is latched)
    assert status == 0, err
    return path, graph, err


def test_recorder_records_every_message_published(recording):
    path, graph, err = recording
    reader = BagReader(path)  # complete: SIGINT finished the file
    assert not reader.truncated
    for topic in TOPICS:
        assert reader.topics[topic].message_count == len(graph.sent[topic]), topic
    assert reader.topics["/robot_description"].message_count == 1
    assert "Traceback" not in err


def check_rosbag2_file(path: Path) -> BagReader:
    """A finished recording as `ros2 bag info/play` need it: profile, schemas, encodings, QoS and metadata."""
    reader = BagReader(path)
    assert not reader.truncated and reader.profile == "ros2"
    meta = reader.rosbag2_metadata
    assert meta is not None and meta["version"] == 9 and meta["message_count"] == reader.message_count
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert {c.topic for c in summary.channels.values()} == set(reader.topics)
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg", channel.topic
        assert schema.name == reader.topics[channel.topic].type and schema.data, channel.topic
        assert channel.metadata.get("offered_qos_profiles"), channel.topic
    for topic, info in reader.topics.items():
        assert info.qos, topic
        if topic not in ("/tf", "/tf_static"):  # written by the recorder itself, not discovered
            assert info.type_hash.startswith("RIHS01_"), topic
    description = reader.topics["/robot_description"].qos
    assert description and all(q.durability == "transient_local" for q in description)
    assert reader.topics["/tf_static"].qos[0].durability == "transient_local"
    assert reader.topics["/tf_static"].qos[0].depth == 1
    return reader


def typestore_of(reader: BagReader):
    """rosbags' Jazzy types and the ones the file's schemas define that it lacks (hoap3_walk_msgs)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    found = {}
    for info in reader.topics.values():
        first, *rest = info.schema.split(f"\n{SEPARATOR}\n")
        found.update(get_types_from_msg(first, info.type))
        for part in rest:
            header, text = part.split("\n", 1)
            package, name = header.removeprefix("MSG: ").split("/")
            found.update(get_types_from_msg(text, f"{package}/msg/{name}"))
    typestore.register({name: fields for name, fields in found.items() if name not in typestore.fielddefs})
    return typestore


def read_with_rosbags(path: Path) -> dict[str, list]:
    """Every message of a finished file deserialized by rosbags (an independent reader): topic -> messages."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    messages: dict[str, list] = {}
    with AnyReader([path], default_typestore=typestore) as bag:
        for connection in bag.connections:
            messages.setdefault(connection.topic, [])
        for connection, _, raw in bag.messages():
            messages[connection.topic].append(bag.deserialize(raw, connection.msgtype))
    return messages


def test_recording_is_a_rosbag2_file_that_rosbags_reads_whole(recording):
    path, graph, _ = recording
    reader = check_rosbag2_file(path)
    messages = read_with_rosbags(path)
    assert set(messages) >= {*TOPICS, "/robot_description", "/tf", "/tf_static"}
    assert sum(len(m) for m in messages.values()) == reader.message_count
    assert [m.data for m in messages["/chatter"]] == [m.data for _, m in graph.sent["/chatter"]]


def test_recording_has_tf_from_joint_states_and_the_tracked_pose(recording):
    path, graph, _ = recording
    reader = BagReader(path)
    tf = [decode_tf_message(m.data) for m in reader.messages(topics=["/tf"])]
    joints = [t for t in tf if t[0].child != "base_link"]
    poses = [t for t in tf if t[0].child == "base_link"]
    assert len(joints) == len(graph.sent["/joint_states"]) and len(poses) == len(graph.sent["/tracking/robot_pose"])
    assert all(len(t) == len(MODEL.joint_names) for t in joints)
    last_pose = graph.sent["/tracking/robot_pose"][-1][1]
    (odom,) = poses[-1]
    assert (odom.parent, odom.child) == ("odom", "base_link")
    assert odom.translation[0] == pytest.approx(last_pose.pose.position.x)
    assert odom.rotation[2] == pytest.approx(last_pose.pose.orientation.z)
    static = [decode_tf_message(m.data) for m in reader.messages(topics=["/tf_static"])]
    assert static and ("map", "odom") in {(t.parent, t.child) for t in static[-1]}
    fixed = {j.child for j in MODEL.joints.values() if j.kind == "fixed"}
    assert {t.child for t in static[-1]} == fixed | {"odom"}
    # Every link of the model is reachable from map through /tf_static and /tf.
    assert {t.child for t in joints[-1]} | fixed | {"base_link"} == set(MODEL.link_names)


class Listener:
    """Raw subscriptions in the test process, spun in a thread."""

    def __init__(self, context, topics: dict[str, type]) -> None:
        self.node = rclpy.create_node("bag_test_listener", context=context)
        self.got = {t: [] for t in topics}
        self.lock = threading.Lock()
        for topic, cls in topics.items():
            qos = (
                QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
                if topic == "/robot_description"
                else 100
            )
            self.node.create_subscription(cls, topic, functools.partial(self._store, topic), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        threading.Thread(target=self.executor.spin, daemon=True).start()

    def _store(self, topic, data):
        with self.lock:
            self.got[topic].append(data)

    def count(self, topic: str) -> int:
        with self.lock:
            return len(self.got[topic])

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def test_player_replays_into_a_fresh_subscriber(recording, context):
    path, _, _ = recording
    reader = BagReader(path)
    topics = {"/chatter": String, "/joint_states": JointState, "/robot_description": String}
    want = {t: [m.data for m in reader.messages(topics=[t])] for t in topics}
    listener = Listener(context, topics)
    try:
        player = run_module(
            "hoap3_walk.cli", "play", str(path), "--rate", "2", "--wait-for-subscribers", "--topics", *topics
        )
        status, err = finish(player, sig=None, timeout=60)
        assert status == 0, err
        wait_for(lambda: all(listener.count(t) >= len(want[t]) for t in topics), 10.0, "every replayed message")
    finally:
        listener.close()
    for topic in topics:
        assert listener.got[topic] == want[topic], topic  # same count, order and bytes


def test_player_start_offset_and_clock(recording, context):
    from rosgraph_msgs.msg import Clock

    path = recording[0]
    reader = BagReader(path)
    first = next(reader.messages(topics=["/chatter"])).log_time
    offset = (first - reader.start_time) / 1e9 + 1.0  # 1 s into the chatter
    start = reader.start_time + round(offset * 1e9)
    want = [m.data for m in reader.messages(topics=["/chatter"]) if m.log_time >= start]
    assert 0 < len(want) < reader.topics["/chatter"].message_count
    listener = Listener(context, {"/chatter": String, "/clock": Clock})
    try:
        player = run_module(
            "hoap3_walk.nodes.player",
            "--ros-args",
            "-p",
            f"file:={path}",
            "-p",
            f"start_offset:={offset:.9f}",
            "-p",
            "clock:=true",
            "-p",
            "topics:=['/chatter']",
            "-p",
            "wait_for_subscribers:=true",
        )
        status, err = finish(player, sig=None, timeout=60)
        assert status == 0, err
        wait_for(lambda: listener.count("/chatter") >= len(want), 10.0, "the replayed messages")
    finally:
        listener.close()
    assert listener.got["/chatter"] == want
    typestore = get_typestore(Stores.ROS2_JAZZY)
    clocks = [typestore.deserialize_cdr(d, "rosgraph_msgs/msg/Clock").clock for d in listener.got["/clock"]]
    times = [c.sec * 1_000_000_000 + c.nanosec for c in clocks]
    assert len(times) > 10 and times == sorted(times)
    assert start - 50_000_000 <= times[0] and times[-1] <= reader.end_time + 50_000_000


def test_player_loops_until_stopped(recording, context):
    path = recording[0]
    once = BagReader(path).topics["/chatter"].message_count
    listener = Listener(context, {"/chatter": String})
    try:
        player = run_module(
            "hoap3_walk.nodes.player",
            "--ros-args",
            "-p",
            f"file:={path}",
            "-p",
            "loop:=true",
            "-p",
            "rate:=5.0",
            "-p",
            "topics:=['/chatter']",
            "-p",
            "wait_for_subscribers:=true",
        )
        wait_for(lambda: listener.count("/chatter") > 2 * once, 30.0, "a third round")
        status, err = finish(player, signal.SIGINT)
    finally:
        listener.close()
    assert status == 0, err
    rounds = listener.got["/chatter"]
    assert rounds[:once] == rounds[once : 2 * once]


def test_sigkill_loses_at_most_the_last_second(context, tmp_path):
    path = tmp_path / "killed.mcap"
    graph = Graph(context)
    recorder = start_recorder(path, "flush_period:=0.5", "tf:=false")
    try:
        graph.wait_matched()
        graph.publish_for(3.0)
        killed_at = time.monotonic()
        recorder.kill()
        recorder.communicate(timeout=20)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        graph.node.destroy_node()
    with pytest.raises(Exception, match="truncated"):
        BagReader(path)
    reader = BagReader(path, allow_truncated=True)
    got = [m.data for m in reader.messages(topics=["/chatter"])]
    sent_before = [m for t, m in graph.sent["/chatter"] if t < killed_at - 1.0]
    assert len(sent_before) > 100
    assert len(got) >= len(sent_before)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    texts = [typestore.deserialize_cdr(d, "std_msgs/msg/String").data for d in got]
    assert texts == [m.data for _, m in graph.sent["/chatter"][: len(texts)]]


def test_sigterm_finishes_the_file_and_topics_that_appear_later_are_recorded(context, tmp_path):
    path = tmp_path / "term.mcap"
    graph = Graph(context)
    recorder = start_recorder(path, "topics:=['chatter', 'late']")
    late_sent = 0
    try:
        graph.wait_matched(topics=("/chatter",))
        graph.publish_for(0.5)
        late = graph.node.create_publisher(String, "late", SENT_HISTORY)  # a topic born mid-run
        wait_for(lambda: late.get_subscription_count() > 0, 20.0, "the recorder to find the new topic")
        for i in range(20):
            late.publish(String(data=f"late {i}"))
            late_sent += 1
        graph.wait_recorded(path, topics=("/chatter",))
        wait_for(lambda: recorded_counts(path).get("/late") == late_sent, 20.0, "the late messages")
    finally:
        status, err = finish(recorder, signal.SIGTERM)
        graph.node.destroy_node()
    assert status == 0, err
    reader = BagReader(path)
    assert reader.rosbag2_metadata is not None
    assert set(reader.topics) == {"/chatter", "/late", "/tf", "/tf_static"}  # the `topics` choice, plus our /tf
    assert reader.topics["/chatter"].message_count == len(graph.sent["/chatter"])
    assert reader.topics["/late"].message_count == late_sent


def test_what_the_recorder_holds_at_its_stop_is_written(context, tmp_path):
    """Messages the recorder's subscriptions hold when it stops are drained into the file, not dropped.

    The recorder is built in this process and never spun, so no periodic drain runs: only the one that
    `close` (the stop's last work) does can write the messages.
    """
    from hoap3_walk.nodes.recorder import Recorder

    path = tmp_path / "held.mcap"
    publisher_node = rclpy.create_node("bag_test_held", context=context)
    publisher = publisher_node.create_publisher(String, "held_topic", 10)
    recorder = Recorder(
        context=context,
        parameter_overrides=[
            Parameter("output", value=str(path)),
            Parameter("topics", value=["/held_topic"]),
            Parameter("tf", value=False),
        ],
    )
    try:
        wait_for(
            lambda: recorder._discover() or publisher.get_subscription_count() > 0, 20.0, "the recorder's subscription"
        )
        for i in range(10):
            publisher.publish(String(data=f"held {i}"))
        assert publisher.wait_for_all_acked(Duration(seconds=10)), "the recorder did not acknowledge the messages"
    finally:
        status = recorder.close()
        recorder.destroy_node()
        publisher_node.destroy_node()
    assert status == 0
    texts = [deserialize_message(m.data, String).data for m in BagReader(path).messages(topics=["/held_topic"])]
    assert texts == [f"held {i}" for i in range(10)]


def test_record_command_records_the_chosen_topics(context, tmp_path):
    path = tmp_path / "cli.mcap"
    node = rclpy.create_node("bag_test_cli", context=context)
    publisher = node.create_publisher(String, "cli_topic", 10)
    other = node.create_publisher(String, "cli_other", 10)
    recorder = run_module("hoap3_walk.cli", "record", "-o", str(path), "--topics", "/cli_topic", "--no-tf")
    try:
        wait_for(lambda: publisher.get_subscription_count() > 0, 20.0, "hoap3-walk record")
        for i in range(10):
            publisher.publish(String(data=str(i)))
            other.publish(String(data=str(i)))
        assert publisher.wait_for_all_acked(Duration(seconds=10))
        wait_for(lambda: recorded_counts(path).get("/cli_topic") == 10, 20.0, "the messages")
        assert other.get_subscription_count() == 0
    finally:
        status, err = finish(recorder, signal.SIGINT)
        node.destroy_node()
    assert status == 0, err
    reader = BagReader(path)
    assert set(reader.topics) == {"/cli_topic"} and reader.topics["/cli_topic"].message_count == 10


@pytest.mark.parametrize(
    ("output", "reason"),
    [("{tmp}/file/run.mcap", "cannot create the folder"), ("/dev/full", "No space left on device")],
)
def test_recorder_write_errors_are_one_clear_message_and_status_1(tmp_path, output, reason):
    (tmp_path / "file").write_text("a file where a folder should be")
    recorder = start_recorder(Path(output.format(tmp=tmp_path)), "overwrite:=true", "flush_period:=0.1")
    status, err = finish(recorder, sig=None, timeout=30)
    assert status == 1
    assert reason in err and "Traceback" not in err


def corrupt_copy(source: Path, target: Path) -> Path:
    data = bytearray(source.read_bytes())
    with source.open("rb") as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[0]
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0x5A
    target.write_bytes(bytes(data))
    return target


def bad_file(source: Path, path: Path, kind: str) -> str:
    """Write a bad copy of `source` to `path`; return the words the error must contain."""
    if kind == "corrupt":
        corrupt_copy(source, path)
    elif kind == "truncated":
        path.write_bytes(source.read_bytes()[: source.stat().st_size // 2])
    elif kind == "text":
        path.write_text("this is not a bag\n")
    elif kind == "empty":
        path.write_bytes(b"")
    return {
        "corrupt": "corrupt",
        "truncated": "truncated",
        "text": "not an MCAP file",
        "missing": "no such file",
        "empty": "empty",
    }[kind]


def test_play_command_refuses_a_corrupt_file_with_a_clear_message(recording, tmp_path):
    path = tmp_path / "corrupt.mcap"
    reason = bad_file(recording[0], path, "corrupt")
    status, err = finish(run_module("hoap3_walk.cli", "play", str(path)), sig=None)
    assert status != 0
    errors = [line for line in err.splitlines() if line.startswith("hoap3-walk play: error: ")]
    assert len(errors) == 1 and reason in errors[0] and "Traceback" not in err
    assert "playing" not in err  # refused before any publisher existed


@pytest.mark.parametrize("kind", ["corrupt", "truncated", "text", "missing", "empty"])
def test_play_refuses_bad_files_before_ros_starts(recording, tmp_path, capsys, monkeypatch, kind):
    import argparse

    from hoap3_walk.commands import play
    from hoap3_walk.nodes import player

    path = tmp_path / f"{kind}.mcap"
    reason = bad_file(recording[0], path, kind)
    monkeypatch.setattr(player, "main", lambda **_: pytest.fail("the player must not start"))
    parser = argparse.ArgumentParser()
    play.add_arguments(parser)
    assert play.run(parser.parse_args([str(path)])) == 2
    err = capsys.readouterr().err
    assert err.startswith("hoap3-walk play: error: ") and reason in err


def test_player_node_refuses_a_bad_file(tmp_path):
    path = tmp_path / "bad.mcap"
    path.write_text("nope")
    status, err = finish(run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}"), sig=None)
    assert status == 1 and "not an MCAP file" in err and "Traceback" not in err


def test_play_of_a_killed_recording_needs_allow_truncated(recording, tmp_path):
    path = tmp_path / "cut.mcap"
    data = recording[0].read_bytes()
    path.write_bytes(data[: len(data) * 3 // 4])
    status, err = finish(
        run_module(
            "hoap3_walk.nodes.player",
            "--ros-args",
            "-p",
            f"file:={path}",
            "-p",
            "allow_truncated:=true",
            "-p",
            "topics:=['/chatter']",
            "-p",
            "rate:=10.0",
        ),
        sig=None,
        timeout=60,
    )
    assert status == 0, err
    assert "published" in err
    status, err = finish(run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}"), sig=None)
    assert status == 1 and "truncated" in err and "Traceback" not in err


# --- the walking graph recorded -------------------------------------------------------------------------------
#
# What "published" means in a live graph. The recorder cannot be subscribed before robot_sim publishes (it
# finds topics by their publishers), so the counts are compared in a window of simulated time well inside
# the recording, [1 s, 20 s) of the walk, by each message's own time: its DDS source timestamp, set by the
# publisher and the same in every reader (the recorder writes it as the publish time); the window's ends
# are the source times of the /clock messages of those simulated times. Unlike header stamps, that covers
# foot_pressure, balance/tilt, cmd_vel and /rosout too. Every publisher numbers its messages (the DDS
# publication sequence number, which the recorder writes in the MCAP sequence field): what it sent in the
# window is every number from the first to the last that the recorder or this process's own subscriptions
# (the witness) got in it, so a message that both missed still counts as published. robot_sim's schedule
# (PERIODS_NS) and the tracker's (TRACKER_PERIOD_NS, by capture stamp) give an independent count of their streams.

WALK_SPEED = 0.05  # m/s forward, the slow walk of the paper's Fig. 5
WALK_SECONDS = 20.0  # s of simulated time walked while recording
KILL_AFTER = 10.0  # s of walking, then the second recorder is killed
KEPT_AFTER_KILL = 9.0  # s of walking that the killed recorder's file must still have
WINDOW = (1.0, WALK_SECONDS)  # s after the walk's start: the counts are compared in here
# robot_sim at real time (it ran at half speed: at 1.0, with two recorders and the witness beside the graph on
# two cores, the robot fell in 3 of 6 runs while the balance loop's feedback delay varied with the load; gait.runner
# now chooses each posture's offset by simulated time). Not unpaced: the tracker and the recorders are outside the
# lockstep, and a graph that takes both cores starves them (2 tracked frames short in a clean-clone run).
REALTIME_FACTOR = 1.0
# Every topic of the walking graph and this test's cmd_vel, with its type.
WALK_TOPICS = {
    "/clock": Clock,
    "/joint_states": JointState,
    "/imu/data_raw": Imu,
    "/foot_pressure": FootPressure,
    "/l_foot/wrench": WrenchStamped,
    "/r_foot/wrench": WrenchStamped,
    "/ground_truth/robot_pose": PoseStamped,
    "/ground_truth/obstacles": ObstacleArray,
    "/tracking/robot_pose": PoseStamped,
    "/tracking/obstacles": ObstacleArray,
    "/tracking/obstacles/markers": MarkerArray,
    "/robot_description": String,
    "/robot_sim/status": DiagnosticArray,
    "/robot_sim/resets": Header,
    "/joint_commands": JointTrajectory,
    "/data_log": DataLog,
    "/interpolator/status": DiagnosticArray,
    "/interpolator/feeding": Bool,
    "/joint_targets": PostureTarget,
    "/gait/state": GaitState,
    "/gait/footprints": MarkerArray,
    "/gait/envelope": VelocityEnvelope,
    "/odom": Odometry,
    "/cop": PointStamped,
    "/cop/reference": PointStamped,
    "/balance/com_offset": Vector3Stamped,
    "/balance/tilt": Float64,
    "/cmd_vel": Twist,
    "/rosout": Log,
    "/parameter_events": ParameterEvent,
    "/diagnostics": DiagnosticArray,
}
# published once: robot_sim's at its start, the tracker's once it has the ground truth's obstacles
LATCHED_TOPICS = ("/robot_description", "/ground_truth/obstacles", "/tracking/obstacles", "/tracking/obstacles/markers")
CHANGE_TOPICS = ("/interpolator/feeding", "/gait/envelope")  # latched too, but published whenever it changes
# one publisher per node: bench record's table says which field of the message names it
PER_NODE_TOPICS = {topic: node_of for topic, (_, node_of) in record.PER_NODE_TOPICS.items()}
SPORADIC_TOPICS = (*PER_NODE_TOPICS, *CHANGE_TOPICS, "/robot_sim/resets")  # the others have messages from the start on
# robot_sim's streams at its default rates, and the tracker's frames at its own (ns of simulated time between
# two stamps)
PERIODS_NS = {
    "/clock": 5_000_000,
    "/joint_states": 10_000_000,
    "/imu/data_raw": 10_000_000,
    "/l_foot/wrench": 10_000_000,
    "/r_foot/wrench": 10_000_000,
    "/ground_truth/robot_pose": 10_000_000,
}
# The tracker is a process of its own that answers /clock: when it sends a frame, in the window's wall-clock
# terms, moves with its lag (1898 of 1900 in the window in a clean-clone run). Its frames are counted by their
# capture stamps (simulated time) instead, on its grid of 100 Hz.
TRACKER_PERIOD_NS = 10_000_000
TICK_NS = 1_000_000  # one joint_commands point per 1 ms tick


class Seen(NamedTuple):
    """One message as a reader got it: publisher key, DDS publication sequence number, source time (ns), bytes."""

    key: str
    sequence: int
    time: int
    data: bytes


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


COMMAND_PERIOD_NS = 50_000_000  # the walk's cmd_vel: 20 Hz of simulated time


class WalkWitness:
    """This process's own raw subscriptions to every topic of the walking graph, and the cmd_vel driver.

    Reliable, 1000-message queues (transient local for the latched topics), subscribed before the graph
    starts. Each message is kept with its DDS publication sequence number and source timestamp: the
    publisher's numbering and time, the same whichever reader got it.
    """

    def __init__(self, context) -> None:
        self.node = rclpy.create_node(
            "bag_walk_witness", context=context, parameter_overrides=[Parameter("use_sim_time", value=True)]
        )
        self.lock = threading.Lock()
        self.got: dict[str, list[tuple[int, int, bytes]]] = {t: [] for t in WALK_TOPICS}
        for topic, cls in WALK_TOPICS.items():
            latched = topic in LATCHED_TOPICS or topic in CHANGE_TOPICS
            durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=durability)
            self.node.create_subscription(cls, topic, functools.partial(self._keep, topic), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        threading.Thread(target=self.executor.spin, daemon=True).start()
        # The driver sends cmd_vel at 20 Hz of simulated time, one message for each 50 ms the /clock messages
        # pass, on an executor of its own. A sim-time timer came late under load and rcl skipped the periods it
        # missed (355 and 349 of 361 in two runs, alone or behind the witness's 2,000 messages a second).
        self.twist = Twist()
        self.driver = rclpy.create_node("bag_walk_driver", context=context)
        self.cmd_vel = self.driver.create_publisher(Twist, "cmd_vel", 10)
        self.next_command_ns: int | None = None
        clock_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.driver.create_subscription(Clock, "/clock", self._drive, clock_qos)
        self.driver_executor = SingleThreadedExecutor(context=context)
        self.driver_executor.add_node(self.driver)
        threading.Thread(target=self.driver_executor.spin, daemon=True).start()

    def _drive(self, msg: Clock) -> None:
        now_ns = stamp_ns(msg.clock)
        if self.next_command_ns is None:
            self.next_command_ns = now_ns
        while self.next_command_ns <= now_ns:  # each 50 ms of simulated time once, late or not
            self.cmd_vel.publish(self.twist)
            self.next_command_ns += COMMAND_PERIOD_NS

    def _keep(self, topic: str, data: bytes, info: dict) -> None:
        with self.lock:
            self.got[topic].append((info["publication_sequence_number"], info["source_timestamp"], data))

    def now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def forward(self, speed: float) -> None:
        twist = Twist()
        twist.linear.x = speed
        self.twist = twist

    def raw(self, topic: str) -> list[tuple[int, int, bytes]]:
        with self.lock:
            return list(self.got[topic])

    def seen(self, topic: str) -> list[Seen]:
        return [seen_message(topic, sequence, time, data) for sequence, time, data in self.raw(topic)]

    def gait_state(self) -> dict:
        """The latest gait/state of gait_generator: phase name, balance (GaitState.BALANCE_*) and steps taken."""
        with self.lock:
            last = self.got["/gait/state"][-1][2] if self.got["/gait/state"] else None
        if last is None:
            return {}
        message = deserialize_message(last, GaitState)
        return {"phase": convert.phase_name(message), "balance": message.balance, "steps": message.steps_taken}

    def close(self) -> None:
        for executor, node in ((self.driver_executor, self.driver), (self.executor, self.node)):
            executor.shutdown()
            node.destroy_node()


def recorded_seen(path: Path) -> dict[str, list[Seen]]:
    """What a finished file holds, per topic, with the MCAP sequence field (the DDS publication sequence number)."""
    found: dict[str, list[Seen]] = {}
    with path.open("rb") as stream:
        reader = make_reader(stream)
        for channel in reader.get_summary().channels.values():
            found.setdefault(channel.topic, [])
        for _, channel, message in reader.iter_messages(log_time_order=True):
            found[channel.topic].append(
                seen_message(channel.topic, message.sequence, message.publish_time, bytes(message.data))
            )
    return found


def in_window(messages, window: tuple[int, int]) -> list:
    return [m for m in messages if window[0] <= m.time < window[1]]


def seen_message(topic: str, sequence: int, time: int, data: bytes) -> Seen:
    """One message as a reader got it. On the per-node topics the message is compared decoded (its repr): a
    node's reader gets the node's own messages (the recorder's /diagnostics) without the 1-3 bytes that pad the
    CDR payload to a multiple of 4 on the wire, so one message comes in two lengths; and the CDR's alignment
    padding is whatever was in the writer's buffer, so serializing it again here gives other bytes again."""
    node_of = PER_NODE_TOPICS.get(topic)
    if node_of is None:
        return Seen("", sequence, time, data)
    message = deserialize_message(data, WALK_TOPICS[topic])
    return Seen(str(node_of(message)), sequence, time, repr(message).encode())


def differences(these, those, most: int = 3) -> list:
    """The first `most` entries of `these` that are not in `those`, without their bytes."""
    rest = set(those)
    return [tuple(e)[:-1] for e in sorted(these) if e not in rest][:most]


def published(messages: list[Seen]) -> set[tuple[str, int]]:
    """(publisher, sequence number) of every message the publishers sent from the first to the last one seen."""
    numbers: dict[str, list[int]] = {}
    for m in messages:
        numbers.setdefault(m.key, []).append(m.sequence)
    return {(key, n) for key, seen in numbers.items() for n in range(min(seen), max(seen) + 1)}


def clock_source_time(witness: WalkWitness, sim_time: float) -> int:
    """The source time (ns, wall clock) of the first /clock message at or after `sim_time` (s)."""
    for _, time_ns, data in witness.raw("/clock"):
        if stamp_ns(deserialize_message(data, Clock).clock) >= round(sim_time * 1e9):
            return time_ns
    pytest.fail(f"no /clock at {sim_time:.3f} s of simulated time")


def last_clock(witness: WalkWitness) -> float:
    """The simulated time (s) in the last /clock message the witness got."""
    raw = witness.raw("/clock")
    return stamp_ns(deserialize_message(raw[-1][2], Clock).clock) * 1e-9 if raw else 0.0


def file_counts_in(path: Path, window: tuple[int, int]) -> Counter:
    """Messages per topic with a publish time in `window` in a file being written (its flushed part)."""
    try:
        reader = BagReader(path, allow_truncated=True)
        return Counter(m.topic for m in reader.messages() if window[0] <= m.publish_time < window[1])
    except Exception:  # caught between two writes
        return Counter()


@pytest.fixture(scope="module")
def walk(context, tmp_path_factory):
    """The walking graph recorded for a 20 s walk (SIGINT at the end), and a second recorder killed after 10 s."""
    folder = tmp_path_factory.mktemp("walk")
    complete, killed = folder / "walk.mcap", folder / "killed.mcap"
    witness = WalkWitness(context)  # before the graph: it hears every topic from its first matched message
    processes = {
        "robot_sim": NodeProcess("robot_sim", "world_file:=none", f"realtime_factor:={REALTIME_FACTOR}"),
        "tracker": NodeProcess("tracker"),  # tracking/*, of robot_sim's ground truth
        **{
            name: NodeProcess(name, "use_sim_time:=true")
            for name in ("interpolator", "gait_generator", "balance_controller")
        },
        # queue_depth: the default 100 lost /clock messages (200 Hz: half a second of lag) on this 2-core machine
        "recorder": NodeProcess("recorder", f"output:={complete}", "discovery_period:=0.1", "queue_depth:=1000"),
        # without /tf (less work for two cores); the flush period is the default, said here
        "recorder_killed": NodeProcess(
            "recorder",
            f"output:={killed}",
            "discovery_period:=0.1",
            "queue_depth:=1000",
            "flush_period:=0.5",
            "tf:=false",
            args=("--ros-args", "-r", "__node:=recorder_killed"),
        ),
    }
    graph = ("robot_sim", "tracker", "interpolator", "gait_generator", "balance_controller")

    def recording_everything() -> bool:
        """Both recorders subscribe to every topic, and their files have the streams (DDS matched them)."""
        subscribed = all(
            {"recorder", "recorder_killed"}
            <= {s.node_name for s in witness.node.get_subscriptions_info_by_topic(topic)}
            for topic in WALK_TOPICS
        )
        return subscribed and all(
            all(counts.get(t, 0) > 0 for t in WALK_TOPICS if t not in SPORADIC_TOPICS)
            for counts in (recorded_counts(complete), recorded_counts(killed))
        )

    def report() -> str:
        return f"state {witness.gait_state()}\n" + "\n".join(
            f"--- {n}\n{p.output[-1500:]}" for n, p in processes.items()
        )

    try:
        assert wait_until(
            lambda: (
                witness.gait_state().get("phase") == "standing"
                and witness.gait_state().get("balance") == GaitState.BALANCE_CLOSED_LOOP
                and recording_everything()
            ),
            180,
            period=0.2,
        ), report()
        graph_topics = {
            name
            for name, _ in witness.node.get_topic_names_and_types()  # with a publisher
            if witness.node.get_publishers_info_by_topic(name)
        }
        steps_before = witness.gait_state().get("steps", 0)
        walk_start = witness.now()
        witness.forward(WALK_SPEED)

        def walked(seconds: float) -> bool:
            return witness.now() >= walk_start + seconds or witness.gait_state().get("phase") == "fallen"

        assert wait_until(lambda: walked(KILL_AFTER), 10 * KILL_AFTER), report()
        killed_at = witness.now()
        processes["recorder_killed"].process.kill()
        processes["recorder_killed"].process.wait(10)
        assert wait_until(lambda: walked(WALK_SECONDS), 10 * (WALK_SECONDS - KILL_AFTER)), report()
        state = witness.gait_state()
        assert state.get("phase") != "fallen", f"the robot fell: {report()}"
        clocks = [p.node_name for p in witness.node.get_publishers_info_by_topic("/clock")]
        assert clocks == ["robot_sim"], f"another graph on this ROS domain? /clock from {clocks}"
        steps = state.get("steps", 0) - steps_before
        # the raw /clock subscription may be a message behind the node's clock
        assert wait_until(lambda: last_clock(witness) >= walk_start + WINDOW[1], 30)
        window = tuple(clock_source_time(witness, walk_start + t) for t in WINDOW)
        # The graph stops first (SIGINT), then the recorder once it wrote all that the witness got in the window.
        for name in graph:  # once: a second SIGINT would interrupt their shutdown
            processes[name].process.send_signal(signal.SIGINT)
        for name in graph:
            processes[name].process.wait(15)
        witnessed = Counter({t: len(in_window(witness.seen(t), window)) for t in WALK_TOPICS})
        wait_until(lambda: file_counts_in(complete, window) >= witnessed, 30, period=0.5)
        status = processes["recorder"].stop(timeout=30)
        assert status == 0, processes["recorder"].output
    finally:
        witness.close()
        for process in processes.values():
            process.stop()
    return SimpleNamespace(
        path=complete,
        killed=killed,
        witness=witness,
        window=window,
        walk_start=walk_start,
        killed_at=killed_at,
        steps=steps,
        graph_topics=graph_topics,
        recorder_output=processes["recorder"].output,
    )


@pytest.fixture(scope="module")
def walk_messages(walk):
    """The complete walk recording deserialized by rosbags, topic -> messages in log-time order."""
    return read_with_rosbags(walk.path)


@pytest.mark.timeout(180)  # a walking graph on a loaded 2-core machine
@pytest.mark.slow
def test_a_20_s_walk_is_recorded_whole_every_message_published_in_a_window_is_in_the_file(walk):
    assert walk.steps >= 10, f"{walk.steps} steps in {WALK_SECONDS} s of walking"
    # every topic of the graph is known here (a new one must be added to WALK_TOPICS), and recorded
    unknown = {t for t in walk.graph_topics if not topic_or_service_is_hidden(t)} - set(WALK_TOPICS)
    assert not unknown, f"topics of the graph this test does not know: {unknown}"
    recorded = recorded_seen(walk.path)
    assert set(recorded) == {*WALK_TOPICS, "/tf", "/tf_static"}
    counted = {}
    for topic in WALK_TOPICS:
        mine, theirs = recorded[topic], walk.witness.seen(topic)
        if topic in LATCHED_TOPICS:  # once, before the recorder existed: transient local brought it
            assert [m.data for m in mine] == [m.data for m in theirs] and len(mine) == 1, topic
            continue
        if topic in CHANGE_TOPICS:  # the state it ended in, as the witness saw it (its history depends on start-up)
            assert mine and theirs and mine[-1].data == theirs[-1].data, topic
            continue
        window_mine, window_theirs = in_window(mine, walk.window), in_window(theirs, walk.window)
        sent = published(window_mine + window_theirs)
        missed = sorted(sent - {(m.key, m.sequence) for m in window_mine})
        assert not missed, f"{topic}: {len(missed)} of {len(sent)} messages published in the window not recorded"
        assert sorted(window_theirs) == sorted(window_mine), (
            f"{topic}: the witness got other messages: only "
            f"the witness's {differences(window_theirs, window_mine)}, only the file's "
            f"{differences(window_mine, window_theirs)}"
        )
        assert len(window_mine) == len(sent), topic  # no message twice
        if window_mine:  # the window is inside the recording: the recorder had the topic before it began
            assert mine[0].time < walk.window[0], topic
        counted[topic] = len(sent)
        # and nothing is missing anywhere in the file: each publisher's numbers have no gap
        assert published(mine) == {(m.key, m.sequence) for m in mine}, f"{topic}: a gap in the file"
    seconds = WINDOW[1] - WINDOW[0]
    for topic, period in PERIODS_NS.items():  # robot_sim's schedule says how many there were
        assert abs(counted[topic] - seconds * 1e9 / period) <= 1, (topic, counted[topic])
    begin, end = (round((walk.walk_start + t) * 1e9) for t in WINDOW)
    frames = sum(
        begin <= stamp_ns(deserialize_message(m.data, PoseStamped).header.stamp) < end
        for m in recorded["/tracking/robot_pose"]
    )
    assert abs(frames - seconds * 1e9 / TRACKER_PERIOD_NS) <= 1, ("/tracking/robot_pose", frames)
    for topic in (
        "/foot_pressure",
        "/joint_commands",
        "/joint_targets",
        "/gait/state",
        "/cop",
        "/cop/reference",
        "/balance/com_offset",
        "/balance/tilt",
        "/data_log",
        "/odom",
    ):
        assert counted[topic] >= 0.95 * 100 * seconds, (topic, counted[topic])  # 100 Hz streams
    assert counted["/cmd_vel"] >= 0.95 * 20 * seconds
    assert "Traceback" not in walk.recorder_output


@pytest.mark.slow
def test_the_walk_recording_reads_back_whole_with_rosbags_and_its_streams_have_no_gaps(walk, walk_messages):
    reader = check_rosbag2_file(walk.path)
    assert sum(len(m) for m in walk_messages.values()) == reader.message_count
    for topic in WALK_TOPICS:
        assert (
            reader.topics[topic].type
            == WALK_TOPICS[topic].__module__.split(".")[0] + "/msg/" + WALK_TOPICS[topic].__name__
        ), topic
        if topic not in LATCHED_TOPICS and topic not in PER_NODE_TOPICS and topic not in CHANGE_TOPICS:
            assert all(q.reliability == "reliable" and q.durability == "volatile" for q in reader.topics[topic].qos)
    assert reader.topics["/tracking/obstacles"].qos[0].durability == "transient_local"
    for topic, period in PERIODS_NS.items():
        stamps = [stamp_ns(m.clock if topic == "/clock" else m.header.stamp) for m in walk_messages[topic]]
        steps = {b - a for a, b in itertools.pairwise(stamps)}
        assert len(stamps) > 2000 and all(abs(s - period) <= 1000 for s in steps), (topic, sorted(steps)[:5])
    # joint_commands: each batch starts where the one before ended, but where the interpolator counted an
    # underrun (its clock passed its last tick: it plans on from the clock, a jump forward); never an overlap.
    # While walking, robot_sim applied a command on every tick (it held none): the stream was whole.
    batches = walk_messages["/joint_commands"]
    assert len(batches) > 1000
    assert all(stamp_ns(p.time_from_start) == (j + 1) * TICK_NS for b in batches for j, p in enumerate(b.points))
    gaps = [
        stamp_ns(a.header.stamp) - stamp_ns(b.header.stamp) - len(b.points) * TICK_NS
        for b, a in itertools.pairwise(batches)
    ]
    assert min(gaps) >= 0, "joint_commands batches overlap"
    status = {kv.key: kv.value for kv in walk_messages["/interpolator/status"][-1].status[0].values}
    assert sum(gap > 0 for gap in gaps) <= int(status["underruns"]), (sorted(gaps)[-5:], status)
    walking = (round(walk.walk_start * 1e9), round((walk.walk_start + WALK_SECONDS) * 1e9))
    held = [
        int(kv.value)
        for m in walk_messages["/robot_sim/status"]
        for kv in m.status[0].values
        if kv.key == "ticks_held" and walking[0] <= stamp_ns(m.header.stamp) <= walking[1]
    ]
    assert len(held) >= WALK_SECONDS - 1 and len(set(held)) == 1, f"robot_sim held ticks while walking: {held}"
    # /tf: one message per joint_states (the joints) and per tracked pose (odom -> base_link)
    assert len(walk_messages["/tf"]) == len(walk_messages["/joint_states"]) + len(walk_messages["/tracking/robot_pose"])
    assert walk_messages["/tf_static"]
    # the typed gait state, decoded by rosbags from the file's schemas: phases, landings, references
    states = walk_messages["/gait/state"]
    phases = {convert.phase_name(m) for m in states}
    assert "fallen" not in phases and {"standing", "transfer", "swing"} <= phases, phases
    landed = [convert.landed_of(m) for m in states if m.landed.side != 0]
    assert len(landed) >= walk.steps and all(step.side in ("l", "r") for step in landed)
    assert all(m.has_zmp_reference and convert.gait_reference_of(m) is not None for m in states)
    assert all(len(m.left) == len(m.right) == 4 for m in walk_messages["/foot_pressure"])


@pytest.mark.slow
def test_a_recorder_killed_after_10_s_of_walking_leaves_the_first_9_s(walk):
    assert walk.killed_at - walk.walk_start >= KILL_AFTER
    with pytest.raises(Exception, match="truncated"):
        BagReader(walk.killed)
    reader = BagReader(walk.killed, allow_truncated=True)
    kept = (
        clock_source_time(walk.witness, walk.walk_start),
        clock_source_time(walk.witness, walk.walk_start + KEPT_AFTER_KILL),
    )
    typestore = typestore_of(reader)
    file = {t: [] for t in reader.topics}
    for m in reader.messages():
        typestore.deserialize_cdr(m.data, m.type)  # every message it kept is whole
        file[m.topic].append(seen_message(m.topic, 0, m.publish_time, m.data))
    assert set(file) == set(WALK_TOPICS)  # tf:=false
    for topic in WALK_TOPICS:
        if topic in LATCHED_TOPICS:
            assert len(file[topic]) == 1, topic
            continue
        if topic in CHANGE_TOPICS:  # the latched state at the recorder's start and the changes after it
            assert file[topic], topic
            continue
        want = sorted((m.key, m.time, m.data) for m in in_window(walk.witness.seen(topic), kept))
        got = sorted((m.key, m.time, m.data) for m in in_window(file[topic], kept))
        assert got == want, (
            f"{topic}: {len(got)} of the {len(want)} messages of the first {KEPT_AFTER_KILL} s; "
            f"only in the file {differences(got, want)}, only the witness's {differences(want, got)}"
        )
    clocks = [typestore.deserialize_cdr(m.data, "rosgraph_msgs/msg/Clock").clock for m in file["/clock"]]
    assert stamp_ns(clocks[-1]) >= round((walk.walk_start + KEPT_AFTER_KILL) * 1e9)
