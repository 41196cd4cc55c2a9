"""`planner` node: paths with clearance (§V) as a ROS 2 service.

Service `plan_path` (nav_msgs/srv/GetPlan): start and goal poses in frame `map` (x, y used; `tolerance` is
ignored: the goal is reached exactly). The response path is empty on failure and the reason is logged.
Publishes `plan` (nav_msgs/Path, frame `map`, transient local: the last plan), `plan/markers`
(visualization_msgs/MarkerArray: namespaces `triangulation`, `channel`, `expanded`, `path`) and `planner/status`
(hoap3_walk_msgs/PlannerStatus, transient local: the account of the last request, with the planner's failure code
and message when it found no path, which the service's answer has no field for).

Obstacles come from the world file (parameter `world_file`, default the package's config/world.yaml) and, once a
message has arrived, from `tracking/obstacles` (hoap3_walk_msgs/ObstacleArray in frame `map`: each obstacle's
footprint polygon on the floor and its height), which then replaces the file's obstacles (the room bounds stay
those of the file; an empty array: no obstacles). A bad array (another frame, a footprint that is not a simple
polygon, a height that is not positive, obstacles that leave no room) is logged and ignored whole.
"""

from __future__ import annotations

import math
import sys

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from visualization_msgs.msg import MarkerArray

from hoap3_walk.interfaces import convert
from hoap3_walk.nodes.convert import plan_markers
from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.run import run
from hoap3_walk.planning.service import PLANNER_PARAMETERS, PlannerService, segment_headings
from hoap3_walk.planning.world import WorldFileError
from hoap3_walk.resources import config_path
from hoap3_walk_msgs.msg import ObstacleArray, PlannerStatus

FRAME = "map"


class Planner(Node):
    """Serves `plan_path`; see the module docstring for topics and the obstacle message."""

    def __init__(self) -> None:
        super().__init__("planner")
        values = declare_all(self, PLANNER_PARAMETERS)
        default = config_path("world.yaml")
        try:
            self.service = PlannerService(values["world_file"], default)
        except WorldFileError as error:
            # A bad file must not kill the node: say why and plan in the package's own room instead.
            self.get_logger().error(f"{error}; using the default world {default}")
            self.service = PlannerService("", default)
        self.add_on_set_parameters_callback(self._on_parameters)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._plan_pub = self.create_publisher(Path, "plan", latched)
        self._marker_pub = self.create_publisher(MarkerArray, "plan/markers", latched)
        self._status_pub = self.create_publisher(PlannerStatus, "planner/status", latched)  # why, for goal_server
        self.create_subscription(ObstacleArray, "tracking/obstacles", self._on_obstacles, 10)
        self.create_service(GetPlan, "plan_path", self._on_plan)
        publish_diagnostics(self, self.service.health)

    # -- inputs ---------------------------------------------------------------------------------------------------

    def _on_parameters(self, params: list) -> SetParametersResult:
        for p in params:
            reason = self.service.set_world_file(p.value) if p.name == "world_file" else None
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _on_obstacles(self, msg: ObstacleArray) -> None:
        try:
            reason = self.service.set_tracked(convert.obstacles_of(msg, FRAME))
        except ValueError as error:
            reason = str(error)
        if reason:
            self.get_logger().warning(f"tracking/obstacles ignored: {reason}", throttle_duration_sec=5.0)

    # -- the service ----------------------------------------------------------------------------------------------

    def _on_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        response.plan.header.frame_id = FRAME
        response.plan.header.stamp = self.get_clock().now().to_msg()
        for name, pose in (("start", request.start), ("goal", request.goal)):
            frame = pose.header.frame_id
            if frame not in ("", FRAME):
                self.get_logger().warning(f"plan_path refused: {name} is in frame '{frame}', expected '{FRAME}'")
                return response
        s = (request.start.pose.position.x, request.start.pose.position.y)
        g = (request.goal.pose.position.x, request.goal.pose.position.y)
        r = float(self.get_parameter("clearance").value)
        result = self.service.plan(s, g, r)
        planned_at = convert.seconds_of(response.plan.header.stamp)
        self._status_pub.publish(convert.planner_status_msg(result, s, g, r, planned_at))
        self._marker_pub.publish(
            plan_markers(result, result.mesh or self.service.mesh, FRAME, self.get_clock().now().to_msg())
        )
        if not result.ok:
            self.get_logger().warning(f"plan_path from {s} to {g} failed ({result.reason.value}): {result.message}")
            return response
        path, pts = response.plan, result.path
        for (x, y), yaw in zip(pts.tolist(), [*segment_headings(pts), None], strict=True):
            ps = PoseStamped(header=path.header)
            ps.pose.position.x, ps.pose.position.y = x, y
            if yaw is None:  # the goal's heading at the end
                ps.pose.orientation = request.goal.pose.orientation
            else:
                ps.pose.orientation.z, ps.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            path.poses.append(ps)
        self._plan_pub.publish(path)
        self.get_logger().info(
            f"plan_path: {len(pts)} points, {result.length:.3f} m, clearance {result.clearance:.3f} m >= {r:.3f} m"
        )
        return response


def main(args: list[str] | None = None) -> int:
    """Run the planner node until Ctrl-C or SIGTERM."""
    return run(Planner, args, name="planner")


if __name__ == "__main__":
    sys.exit(main())
