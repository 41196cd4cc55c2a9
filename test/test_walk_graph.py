"""The closed loop gait_generator -> interpolator -> robot_sim as separate processes over DDS."""

import math
import threading

import pytest
from conftest import wait_until
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SIM_TIME = "use_sim_time:=true"


class GraphWatcher:
    def __init__(self, node):
        self.lock = threading.Lock()
        self.poses, self.states = [], []
        node.create_subscription(PoseStamped, "tracking/robot_pose", self.on_pose, 50)
        node.create_subscription(DiagnosticArray, "gait/state", self.on_state, 200)

    def on_pose(self, msg):
        with self.lock:
            self.poses.append(msg.pose.position)

    def on_state(self, msg):
        with self.lock:
            self.states.append({kv.key: kv.value for kv in msg.status[0].values})

    def latest_state(self):
        with self.lock:
            return self.states[-1] if self.states else {}

    def heights(self):
        with self.lock:
            return [p.z for p in self.poses]

    def x(self):
        with self.lock:
            return self.poses[-1].x if self.poses else 0.0


@pytest.fixture(scope="module")
def graph(ros):
    import conftest
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    processes = [conftest.NodeProcess("robot_sim", "world_file:=none"),
                 conftest.NodeProcess("interpolator", SIM_TIME),
                 conftest.NodeProcess("gait_generator", SIM_TIME)]
    node = Node("walk_graph_test", parameter_overrides=[Parameter("use_sim_time", value=True)])
    ros.add_node(node)
    watcher = GraphWatcher(node)
    publisher = node.create_publisher(Twist, "cmd_vel", 100)
    assert wait_until(lambda: watcher.latest_state().get("phase") == "standing", 90), processes[2].output
    yield processes, node, watcher, publisher
    ros.remove_node(node)
    node.destroy_node()
    for process in processes:
        process.stop()


def outputs(processes, lines: int = 25) -> str:
    """The last lines of every node's output, for a failure to name what the nodes saw."""
    return "\n".join(f"--- {p.process.args[0].rsplit('/', 1)[-1]}:\n" + "".join(p.lines[-lines:]) for p in processes)


def drive(node, publisher, twist, seconds, condition=None):
    """Publish `twist` at 20 Hz for `seconds` of simulated time (or until `condition()`)."""
    clock = node.get_clock()
    end = clock.now().nanoseconds * 1e-9 + seconds

    def done():
        publisher.publish(twist)
        return clock.now().nanoseconds * 1e-9 >= end or (condition is not None and condition())

    wait_until(done, timeout=seconds * 6 + 30, period=0.05)


def forward(speed):
    twist = Twist()
    twist.linear.x = speed
    return twist


def test_walks_over_dds_and_zero_velocity_returns_to_double_support_within_two_steps(graph):
    processes, node, watcher, publisher = graph
    start_x = watcher.x()
    drive(node, publisher, forward(0.05), 30.0, lambda: int(watcher.latest_state().get("steps", "0")) >= 8)
    assert int(watcher.latest_state()["steps"]) >= 8, outputs(processes)
    steps_at_stop = int(watcher.latest_state()["steps"])
    drive(node, publisher, Twist(), 10.0, lambda: watcher.latest_state().get("phase") == "standing")
    assert watcher.latest_state()["phase"] == "standing"
    assert int(watcher.latest_state()["steps"]) - steps_at_stop <= 2
    assert min(watcher.heights()) > 0.2, "the robot fell\n" + outputs(processes)
    assert watcher.x() - start_x > 0.2
    assert all(p.process.poll() is None for p in processes)


def test_a_flood_of_bad_cmd_vel_neither_stops_the_node_nor_makes_the_robot_fall(graph):
    processes, node, watcher, publisher = graph
    start_x = watcher.x()
    bad_values = [math.nan, math.inf, -math.inf, 1e9, -1e9]
    for i in range(1000):
        twist = forward(0.05)
        if i % 2:
            field = ("x", "y", "z")[i % 3]
            setattr(twist.linear if i % 4 == 1 else twist.angular, field, bad_values[i % len(bad_values)])
        publisher.publish(twist)
    drive(node, publisher, forward(0.05), 4.0)
    assert processes[2].wait_for_output("cmd_vel refused", 10)
    assert processes[2].process.poll() is None
    assert min(watcher.heights()) > 0.2, "the robot fell\n" + outputs(processes)
    assert watcher.x() > start_x + 0.05, "the walk in progress stopped"
    drive(node, publisher, Twist(), 10.0, lambda: watcher.latest_state().get("phase") == "standing")
