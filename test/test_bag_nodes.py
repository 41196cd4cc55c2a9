"""recorder and player over real DDS: counts, rosbags, QoS, /tf, SIGINT/SIGTERM/SIGKILL, bad files.

The recorder and the player run as their own processes (as `ros2 run` starts them); the publishers and
subscribers of the graph are in the test process. Recordings are a few seconds long: the issue's 20 s
walk recording (and its 10 s SIGKILL) are the same assertions on the walking graph, pending that graph.
"""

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


def test_player_replays_into_a_fresh_subscriber(recording, context):
    path, _, _ = recording
    reader = BagReader(path)
    topics = ["/chatter", "/joint_states", "/robot_description"]
    want = {t: [m.data for m in reader.messages(topics=[t])] for t in topics}
    node = rclpy.create_node("bag_test_listener", context=context)
    got = {t: [] for t in topics}
    lock = threading.Lock()

    def listen(topic):
        def callback(data):
            with lock:
                got[topic].append(data)
        return callback

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, "/chatter", listen("/chatter"), 100, raw=True)
    node.create_subscription(JointState, "/joint_states", listen("/joint_states"), 100, raw=True)
    node.create_subscription(String, "/robot_description", listen("/robot_description"), latched, raw=True)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        player = run_module("hoap3_walk.cli", "play", str(path), "--rate", "2", "--wait-for-subscribers",
                            "--topics", *topics)
        status, err = finish(player, sig=None, timeout=60)
        assert status == 0, err
        wait_for(lambda: all(len(got[t]) >= len(want[t]) for t in topics), 10.0, "every replayed message")
    finally:
        executor.shutdown()
        node.destroy_node()
    for topic in topics:
        assert got[topic] == want[topic], topic  # same count, order and bytes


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


def test_sigterm_finishes_the_file(context, tmp_path):
    path = tmp_path / "term.mcap"
    graph = Graph(context)
    recorder = start_recorder(path, "topics:=['chatter']")
    try:
        wait_for(lambda: graph.publishers["/chatter"].get_subscription_count() > 0, 20.0, "the recorder")
        graph.publish_for(0.5)
        graph.wait_acked()
        wait_for(lambda: recorded_counts(path).get("/chatter") == len(graph.sent["/chatter"]), 20.0, "the messages")
    finally:
        status, err = finish(recorder, signal.SIGTERM)
        graph.node.destroy_node()
    assert status == 0, err
    reader = BagReader(path)
    assert reader.rosbag2_metadata is not None
    assert set(reader.topics) == {"/chatter", "/tf", "/tf_static"}  # the `topics` choice, plus our /tf
    assert reader.topics["/chatter"].message_count == len(graph.sent["/chatter"])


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


@pytest.mark.parametrize("kind", ["corrupt", "truncated", "text", "missing", "empty"])
def test_play_refuses_a_bad_file_with_a_clear_message(recording, tmp_path, kind):
    source = recording[0]
    path = tmp_path / f"{kind}.mcap"
    if kind == "corrupt":
        corrupt_copy(source, path)
    elif kind == "truncated":
        path.write_bytes(source.read_bytes()[: source.stat().st_size // 2])
    elif kind == "text":
        path.write_text("this is not a bag\n")
    elif kind == "empty":
        path.write_bytes(b"")
    reason = {"corrupt": "corrupt", "truncated": "truncated", "text": "not an MCAP file", "missing": "no such file",
              "empty": "empty"}[kind]
    status, err = finish(run_module("hoap3_walk.cli", "play", str(path)), sig=None)
    assert status != 0
    assert err.startswith("hoap3-walk play: error: ") and reason in err and "Traceback" not in err
    assert "playing" not in err  # refused before any publisher existed


def test_player_node_refuses_a_bad_file(tmp_path):
    path = tmp_path / "bad.mcap"
    path.write_text("nope")
    status, err = finish(run_module("hoap3_walk.nodes.player", "--ros-args", "-p", f"file:={path}"), sig=None)
    assert status == 1 and "not an MCAP file" in err and "Traceback" not in err


def test_play_of_a_killed_recording_needs_allow_truncated(recording, tmp_path):
    path = tmp_path / "cut.mcap"
    data = recording[0].read_bytes()
    path.write_bytes(data[: len(data) * 3 // 4])
    status, err = finish(run_module("hoap3_walk.cli", "play", str(path), "--allow-truncated", "--topics", "/chatter",
                                    "--rate", "10"), sig=None, timeout=60)
    assert status == 0, err
    assert "truncated" in err and "published" in err


@pytest.mark.skip(reason="pending: the walking graph (robot_sim, interpolator, gait_generator, ...) does not exist "
                  "yet; the same assertions as above on a 20 s walk and a SIGKILL after 10 s")
def test_record_a_20_s_walk():
    raise NotImplementedError
