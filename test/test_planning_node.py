import itertools
import math
import time

import pytest
import rclpy
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from visualization_msgs.msg import Marker, MarkerArray

from hoap3_walk.nodes.planner import Planner, markers_to_obstacles

pytestmark = pytest.mark.ros


def pose(x, y):
    p = PoseStamped()
    p.header.frame_id = "map"
    p.pose.position.x, p.pose.position.y = x, y
    p.pose.orientation.w = 1.0
    return p


@pytest.fixture
def graph(ros):
    # the test process's one rclpy context and executor (conftest): another init would break the others
    planner = Planner()
    client_node = rclpy.create_node("planner_test_client")
    ros.add_node(planner)
    ros.add_node(client_node)
    try:
        yield planner, client_node
    finally:
        ros.remove_node(planner)
        ros.remove_node(client_node)
        planner.destroy_node()
        client_node.destroy_node()


def call(client, start, goal, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout)
    req = GetPlan.Request()
    req.start, req.goal = start, goal
    future = client.call_async(req)
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert future.done(), "plan_path did not answer"
    return future.result()


def test_plan_path_over_dds_and_latched_plan(graph):
    _planner, node = graph
    got = []
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Path, "plan", got.append, latched)
    client = node.create_client(GetPlan, "plan_path")
    res = call(client, pose(0.4, 0.5), pose(3.6, 2.5))
    poses = res.plan.poses
    assert res.plan.header.frame_id == "map"
    assert len(poses) > 2
    assert (poses[0].pose.position.x, poses[0].pose.position.y) == pytest.approx((0.4, 0.5))
    assert (poses[-1].pose.position.x, poses[-1].pose.position.y) == pytest.approx((3.6, 2.5))
    # The only way through the divider is its 0.5 m door at y 1.25..1.75 m.
    xy = [(p.pose.position.x, p.pose.position.y) for p in poses]
    crossing = [a[1] + (2.0 - a[0]) * (b[1] - a[1]) / (b[0] - a[0]) for a, b in itertools.pairwise(xy)
                if (a[0] - 2.0) * (b[0] - 2.0) <= 0 and a[0] != b[0]]
    assert len(crossing) == 1 and 1.47 - 1e-6 <= crossing[0] <= 1.53 + 1e-6
    deadline = time.monotonic() + 10
    while not got and time.monotonic() < deadline:
        time.sleep(0.01)
    assert got and len(got[-1].poses) == len(poses)


def test_failures_give_an_empty_path_and_bad_parameters_are_refused(graph):
    planner, node = graph
    client = node.create_client(GetPlan, "plan_path")
    assert call(client, pose(2.0, 0.5), pose(3.6, 2.5)).plan.poses == []  # start inside the divider
    assert call(client, pose(math.nan, 0.5), pose(3.6, 2.5)).plan.poses == []
    wrong = pose(0.4, 0.5)
    wrong.header.frame_id = "odom"
    assert call(client, wrong, pose(3.6, 2.5)).plan.poses == []
    result = planner.set_parameters([Parameter("clearance", value=-1.0)])[0]
    assert not result.successful and result.reason
    result = planner.set_parameters([Parameter("world_file", value="/nonexistent/world.yaml")])[0]
    assert not result.successful and "cannot read" in result.reason
    # A wider robot no longer fits the door.
    assert planner.set_parameters([Parameter("clearance", value=0.26)])[0].successful
    assert call(client, pose(0.4, 0.5), pose(3.6, 2.5)).plan.poses == []


def test_tracked_obstacles_replace_the_file(graph):
    _planner, node = graph
    pub = node.create_publisher(MarkerArray, "tracking/obstacles", 10)
    msg = MarkerArray()
    wall = Marker()
    wall.type, wall.action = Marker.CUBE, Marker.ADD
    wall.pose.position.x, wall.pose.position.y = 2.0, 1.5
    wall.pose.orientation.w = 1.0
    wall.scale.x, wall.scale.y, wall.scale.z = 0.2, 3.2, 0.5  # a wall across the whole room
    msg.markers.append(wall)
    client = node.create_client(GetPlan, "plan_path")
    deadline = time.monotonic() + 10
    blocked = False
    while time.monotonic() < deadline and not blocked:
        pub.publish(msg)
        blocked = call(client, pose(0.4, 0.5), pose(3.6, 2.5)).plan.poses == []
    assert blocked, "the tracked wall did not reach the planner"


def test_marker_conversion_checks_its_input():
    m = Marker()
    m.type = Marker.LINE_STRIP
    m.points = [Point(x=0.0, y=0.0), Point(x=1.0, y=0.0), Point(x=0.0, y=1.0), Point(x=0.0, y=0.0)]
    obs = markers_to_obstacles(MarkerArray(markers=[m]))
    assert obs[0].kind == "polygon" and len(obs[0].vertices) == 3
    cyl = Marker()
    cyl.type = Marker.CYLINDER
    cyl.pose.orientation.w = 1.0
    cyl.scale.x = cyl.scale.y = 0.4
    assert markers_to_obstacles(MarkerArray(markers=[cyl]))[0].radius == pytest.approx(0.2)
    cyl.scale.x = math.nan
    with pytest.raises(ValueError, match="NaN"):
        markers_to_obstacles(MarkerArray(markers=[cyl]))
    sphere = Marker()
    sphere.type = Marker.SPHERE
    with pytest.raises(ValueError, match="not CUBE"):
        markers_to_obstacles(MarkerArray(markers=[sphere]))
    clear = Marker()
    clear.action = Marker.DELETEALL
    assert markers_to_obstacles(MarkerArray(markers=[clear])) is None
