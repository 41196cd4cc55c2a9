"""`hoap3-walk bench record`: does the recorder keep every message of the graph, and at what CPU cost.

The walking graph is not complete yet, so this drives a synthetic graph (`"graph": "synthetic"`) with
the topics and types of the real one (robot_sim, interpolator, balance_controller) at rates at or above
their defaults, all published from this process: joint_states 100 Hz, imu/data_raw 200 Hz,
foot_pressure 200 Hz (8 FSR forces, Float64MultiArray), l_foot/wrench and r_foot/wrench 200 Hz,
tracking/robot_pose 100 Hz, /clock 200 Hz (robot_sim's default), joint_commands 100 Hz
(trajectory_msgs/JointTrajectory batches of 10 ticks x 21 joints, as the interpolator sends), data_log
60 Hz (Float64MultiArray of 61 values), cop 100 Hz (PointStamped) and robot_description once (transient
local). The recorder runs as its own process, as `ros2 run` starts it.

For `duration` s (60, quick 5) after every topic is matched, the graph publishes; then it waits until
each publisher's messages are acknowledged and the recorder has written them (or 20 s pass), stops
the recorder with SIGINT and reads the file. Figures: per topic `published` and `recorded`, `lost`
(sum of published - recorded), `bytes_per_s` (file size over the duration), `recorder_cpu_fraction`
(its user + system CPU time from /proc/<pid>/stat over the publishing window, in cores).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

NOMINAL_HZ = {
    "/joint_states": 100.0, "/imu/data_raw": 200.0, "/foot_pressure": 200.0, "/l_foot/wrench": 200.0,
    "/r_foot/wrench": 200.0, "/tracking/robot_pose": 100.0, "/clock": 200.0, "/joint_commands": 100.0,
    "/data_log": 60.0, "/cop": 100.0,
}
JOINTS = 21
BATCH = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--record-duration: seconds of publishing (default 60, quick 5)."""
    parser.add_argument("--record-duration", type=float, default=None, metavar="S",
                        help="bench record: seconds of publishing (default 60, --quick 5)")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time (s) of a process, from /proc/<pid>/stat."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class SyntheticGraph:
    """One node publishing the walking graph's topics at their rates from three timers."""

    def __init__(self, context: Any) -> None:
        import rclpy
        from builtin_interfaces.msg import Duration
        from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import Float64MultiArray, String
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        from hoap3_walk.resources import urdf_path

        self.node = rclpy.create_node("synthetic_graph", context=context)
        node = self.node
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.description = node.create_publisher(String, "robot_description", latched)
        self.description_text = urdf_path().read_text()
        types = {"/joint_states": JointState, "/imu/data_raw": Imu, "/foot_pressure": Float64MultiArray,
                 "/l_foot/wrench": WrenchStamped, "/r_foot/wrench": WrenchStamped,
                 "/tracking/robot_pose": PoseStamped, "/clock": Clock, "/joint_commands": JointTrajectory,
                 "/data_log": Float64MultiArray, "/cop": PointStamped}
        self.publishers = {t: node.create_publisher(cls, t, 100) for t, cls in types.items()}
        self.published = dict.fromkeys(types, 0)
        self.payload_bytes = 0
        self.tick = 0
        from hoap3_walk.model.kinematics import RobotModel

        names = RobotModel.from_urdf(urdf_path()).joint_names  # the real names: the recorder computes /tf
        joint_state = JointState(name=names[:JOINTS], position=[0.0] * JOINTS,
                                 velocity=[0.0] * JOINTS, effort=[0.0] * JOINTS)
        imu = Imu()
        imu.header.frame_id = "imu_link"
        imu.orientation_covariance[0] = -1.0
        pressure = Float64MultiArray(data=[0.0] * 8)
        commands = JointTrajectory(joint_names=list(names[:JOINTS]), points=[
            JointTrajectoryPoint(positions=[0.0] * JOINTS, time_from_start=Duration(nanosec=1_000_000 * (j + 1)))
            for j in range(BATCH)])
        self.messages = {"/joint_states": joint_state, "/imu/data_raw": imu, "/foot_pressure": pressure,
                         "/l_foot/wrench": WrenchStamped(), "/r_foot/wrench": WrenchStamped(),
                         "/tracking/robot_pose": PoseStamped(), "/clock": Clock(), "/joint_commands": commands,
                         "/data_log": Float64MultiArray(data=[0.0] * 61), "/cop": PointStamped()}
        self.messages["/tracking/robot_pose"].header.frame_id = "map"
        self.messages["/tracking/robot_pose"].pose.orientation.w = 1.0
        self._timers = []
        self.running = False

    def start(self) -> None:
        """Publish robot_description and start the timers."""
        from std_msgs.msg import String

        self.description.publish(String(data=self.description_text))
        self.running = True
        groups = {200.0: ["/clock", "/imu/data_raw", "/foot_pressure", "/l_foot/wrench", "/r_foot/wrench"],
                  100.0: ["/joint_states", "/tracking/robot_pose", "/joint_commands", "/cop"],
                  60.0: ["/data_log"]}
        for hz, topics in groups.items():
            self._timers.append(self.node.create_timer(1.0 / hz, lambda t=topics: self._publish(t)))

    def stop(self) -> None:
        """Stop publishing."""
        self.running = False
        for timer in self._timers:
            timer.cancel()

    def _publish(self, topics: list[str]) -> None:
        if not self.running:
            return
        now = self.node.get_clock().now().to_msg()
        self.tick += 1
        phase = 0.001 * self.tick
        for topic in topics:
            message = self.messages[topic]
            if topic == "/clock":
                message.clock = now
            else:
                if hasattr(message, "header"):
                    message.header.stamp = now
                if topic == "/joint_states":
                    message.position = [math.sin(phase + i) for i in range(JOINTS)]
                elif topic == "/joint_commands":
                    for j, point in enumerate(message.points):
                        point.positions = [phase + 0.001 * j] * JOINTS
            self.publishers[topic].publish(message)
            self.published[topic] += 1

    def all_matched(self) -> bool:
        """True when the recorder is subscribed to every topic."""
        return all(p.get_subscription_count() > 0 for p in self.publishers.values()) and \
            self.description.get_subscription_count() > 0


def _recorded(path: Path) -> dict[str, int]:
    from hoap3_walk.bag.errors import BagError
    from hoap3_walk.bag.reader import BagReader

    try:
        return {n: t.message_count for n, t in BagReader(path, allow_truncated=True).topics.items()}
    except BagError:
        return {}


def _compression(path: Path) -> str:
    from mcap.reader import make_reader

    with path.open("rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    return chunks[0].compression if chunks else ""


def run(args: argparse.Namespace) -> dict:
    """Publish the synthetic graph for the duration into a recorder process and compare counts."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor

    from hoap3_walk.bag.reader import BagReader

    duration = args.record_duration or (5.0 if args.quick else 60.0)
    workdir = Path(tempfile.mkdtemp(prefix="hoap3_bench_record_"))
    output = workdir / "run.mcap"
    context = rclpy.Context()
    rclpy.init(context=context)
    graph = SyntheticGraph(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(graph.node)
    root = Path(__file__).resolve().parents[2]
    recorder = subprocess.Popen([sys.executable, "-m", "hoap3_walk.nodes.recorder", "--ros-args",
                                 "-p", f"output:={output}", "-p", "discovery_period:=0.2"],
                                cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        while not graph.all_matched():
            if time.monotonic() > deadline or recorder.poll() is not None:
                raise RuntimeError("the recorder did not subscribe to every topic within 30 s")
            executor.spin_once(timeout_sec=0.05)
        graph.start()
        cpu0, own0, wall0 = cpu_seconds(recorder.pid), time.process_time(), time.monotonic()
        while time.monotonic() - wall0 < duration:
            executor.spin_once(timeout_sec=0.01)
        cpu1, own1, wall1 = cpu_seconds(recorder.pid), time.process_time(), time.monotonic()
        graph.stop()
        for publisher in graph.publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=10.0))
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:  # until the recorder has flushed everything it got
            counts = _recorded(output)
            if all(counts.get(t, 0) >= n for t, n in graph.published.items()):
                break
            executor.spin_once(timeout_sec=0.25)
    finally:
        if recorder.poll() is None:
            recorder.send_signal(signal.SIGINT)
        try:
            _, err = recorder.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            recorder.kill()
            _, err = recorder.communicate()
        executor.shutdown()
        graph.node.destroy_node()
        rclpy.try_shutdown(context=context)
    if recorder.returncode != 0:
        raise RuntimeError(f"the recorder failed (status {recorder.returncode}): {err[-2000:]}")
    reader = BagReader(output)
    elapsed = wall1 - wall0
    topics = {}
    for topic, hz in NOMINAL_HZ.items():
        info = reader.topics.get(topic)
        recorded = info.message_count if info else 0
        topics[topic] = {"published": graph.published[topic], "recorded": recorded, "nominal_hz": hz,
                         "published_hz": graph.published[topic] / elapsed}
    lost = sum(max(0, t["published"] - t["recorded"]) for t in topics.values())
    size = output.stat().st_size
    result = {
        "graph": "synthetic",
        "duration_s": elapsed,
        "topics": topics,
        "lost": lost,
        "bytes_per_s": size / elapsed,
        "file_bytes": size,
        "messages_per_s": sum(t["published"] for t in topics.values()) / elapsed,
        "recorder_cpu_fraction": (cpu1 - cpu0) / elapsed,
        "graph_cpu_fraction": (own1 - own0) / elapsed,
        "tf_messages": reader.topics["/tf"].message_count if "/tf" in reader.topics else 0,
        "robot_description_recorded": reader.topics.get("/robot_description") is not None,
        "compression": _compression(output),
    }
    output.unlink()
    workdir.rmdir()
    return result
