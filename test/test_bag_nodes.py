"""recorder and player over real DDS: counts, rosbags, QoS, /tf, SIGINT/SIGTERM/SIGKILL, bad files.

The recorder and the player run as their own processes (as `ros2 run` starts them); the publishers and
subscribers of the graph are in the test process. Recordings are a few seconds long: the issue's 20 s
walk recording (and its 10 s SIGKILL) are the same assertions on the walking graph, pending that graph.
"""

import functools
import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from hoap3_walk.bag.reader import BagReader
from hoap3_walk.bag.tf import decode_tf_message
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.resources import urdf_path

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
MODEL = RobotModel.from_urdf(urdf_path())
TOPICS = ("/chatter", "/joint_states", "/tracking/robot_pose")


def run_module(module: str, *args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **popen)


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


def wait_for(condition, timeout: float, what: str, poll: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(poll)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def recorded_counts(path: Path) -> dict[str, int]:
    """Topic message counts of a file being written (its flushed part)."""
    try:
        reader = BagReader(path, allow_truncated=True)
    except Exception:  # not created yet, or caught between two writes of the header
        return {}
    return {name: info.message_count for name, info in reader.topics.items()}


class Graph:
    """Publishers of a small graph in the test process: chatter, joint_states, robot pose, robot_description."""

    def __init__(self, context: rclpy.Context) -> None:
        self.node = rclpy.create_node("bag_test_graph", context=context)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.description = self.node.create_publisher(String, "robot_description", latched)
        self.publishers = {"/chatter": self.node.create_publisher(String, "chatter", 10),
                           "/joint_states": self.node.create_publisher(JointState, "joint_states", 10),
                           "/tracking/robot_pose": self.node.create_publisher(PoseStamped, "tracking/robot_pose", 10)}
        self.sent: dict[str, list[tuple[float, object]]] = {t: [] for t in TOPICS}
        self.index = 0

    def publish_description(self) -> None:
        self.description.publish(String(data=urdf_path().read_text()))

    def wait_matched(self, timeout: float = 20.0) -> None:
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in self.publishers.values()), timeout,
                 "the recorder to subscribe")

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

    def wait_acked(self) -> None:
        for publisher in self.publishers.values():
            assert publisher.wait_for_all_acked(Duration(seconds=10))


@pytest.fixture(scope="module")
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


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
        graph.wait_acked()
        want = {t: len(m) for t, m in graph.sent.items()}
        wait_for(lambda: all(recorded_counts(path).get(t) == n for t, n in want.items()), 20.0,
                 "the recorder to write every message")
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


def test_recording_is_a_rosbag2_file_that_rosbags_reads_whole(recording):
    path, graph, _ = recording
    reader = BagReader(path)
    assert reader.profile == "ros2"
    meta = reader.rosbag2_metadata
    assert meta is not None and meta["version"] == 9 and meta["message_count"] == reader.message_count
    description = reader.topics["/robot_description"].qos
    assert description and all(q.durability == "transient_local" for q in description)
    assert reader.topics["/tf_static"].qos[0].durability == "transient_local"
    assert reader.topics["/tf_static"].qos[0].depth == 1
    assert reader.topics["/chatter"].type_hash.startswith("RIHS01_")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    count = 0
    texts = []
    with AnyReader([path], default_typestore=typestore) as bag:
        assert {c.topic for c in bag.connections} >= {*TOPICS, "/robot_description", "/tf", "/tf_static"}
        for connection, _, raw in bag.messages():
            message = bag.deserialize(raw, connection.msgtype)
            count += 1
            if connection.topic == "/chatter":
                texts.append(message.data)
    assert count == reader.message_count
    assert texts == [m.data for _, m in graph.sent["/chatter"]]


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
            qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL) if topic == "/robot_description" \
                else 100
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
        player = run_module("hoap3_walk.cli", "play", str(path), "--rate", "2", "--wait-for-subscribers",
                            "--topics", *topics)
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
        player = run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}",
                            "-p", f"start_offset:={offset:.9f}", "-p", "clock:=true", "-p", "topics:=['/chatter']",
                            "-p", "wait_for_subscribers:=true")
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
        player = run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}", "-p", "loop:=true",
                            "-p", "rate:=5.0", "-p", "topics:=['/chatter']", "-p", "wait_for_subscribers:=true")
        wait_for(lambda: listener.count("/chatter") > 2 * once, 30.0, "a third round")
        status, err = finish(player, signal.SIGINT)
    finally:
        listener.close()
    assert status == 0, err
    rounds = listener.got["/chatter"]
    assert rounds[:once] == rounds[once:2 * once]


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
    assert texts == [m.data for _, m in graph.sent["/chatter"][:len(texts)]]


def test_sigterm_finishes_the_file_and_topics_that_appear_later_are_recorded(context, tmp_path):
    path = tmp_path / "term.mcap"
    graph = Graph(context)
    recorder = start_recorder(path, "topics:=['chatter', 'late']")
    late_sent = 0
    try:
        chatter = graph.publishers["/chatter"]
        wait_for(lambda: chatter.get_subscription_count() > 0, 20.0, "the recorder")
        graph.publish_for(0.5)
        late = graph.node.create_publisher(String, "late", 10)  # a topic born mid-run
        wait_for(lambda: late.get_subscription_count() > 0, 20.0, "the recorder to find the new topic")
        for i in range(20):
            late.publish(String(data=f"late {i}"))
            late_sent += 1
        assert late.wait_for_all_acked(Duration(seconds=10))
        graph.wait_acked()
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


@pytest.mark.parametrize(("output", "reason"), [
    ("{tmp}/file/run.mcap", "cannot create the folder"), ("/dev/full", "No space left on device")])
def test_recorder_write_errors_are_one_clear_message_and_status_1(tmp_path, output, reason):
    (tmp_path / "file").write_text("a file where a folder should be")
    recorder = start_recorder(Path(output.format(tmp=tmp_path)), "overwrite:=true", "flush_period:=0.1")
    status, err = finish(recorder, sig=None, timeout=30)
    assert status == 1
    assert reason in err and "Traceback" not in err


def corrupt_copy(source: Path, target: Path) -> Path:
    data = bytearray(source.read_bytes())
    with source.open("rb") as stream:
        from mcap.reader import make_reader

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
    return {"corrupt": "corrupt", "truncated": "truncated", "text": "not an MCAP file", "missing": "no such file",
            "empty": "empty"}[kind]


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
    status, err = finish(run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}",
                                    "-p", "allow_truncated:=true", "-p", "topics:=['/chatter']", "-p", "rate:=10.0"),
                         sig=None, timeout=60)
    assert status == 0, err
    assert "published" in err
    status, err = finish(run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}"), sig=None)
    assert status == 1 and "truncated" in err and "Traceback" not in err


@pytest.mark.skip(reason="pending: the walking graph (robot_sim, interpolator, gait_generator, ...) does not exist "
                  "yet; the same assertions as above on a 20 s walk and a SIGKILL after 10 s")
def test_record_a_20_s_walk():
    raise NotImplementedError
