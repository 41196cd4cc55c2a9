"""path_follower: path execution (§VII) as a ROS 2 node, feeding footsteps to gait_generator.

Subscribes `plan` (nav_msgs/Path in `map`, as the planner publishes it: the positions are the path, the
last pose's orientation is the goal heading, a zero quaternion asks for none; an empty path stops the
walk), `tracking/robot_pose` (geometry_msgs/PoseStamped, base_link in `map`), `joint_states` (for the
soles by forward kinematics from the tracked base) and `gait/state` (hoap3_walk_msgs/GaitState from
gait_generator: phase, the footstep being taken and the one that landed; PHASE_FALLEN ends the walk as a
fall does).

Publishes `footsteps` (hoap3_walk_msgs/FootstepArray: sole placements in the generator's frame, the
frame its gait states are in; an empty array stops the walk) a few steps ahead at a time
(`lookahead_steps`), planned again after every landing from the tracked feet, and
`path_follower/status` (hoap3_walk_msgs/PathFollowerStatus: state idle / walking / reached / failed,
reason, progress along the path, remaining, cross-track and heading error, distance to the goal, steps
landed and still planned, and the inputs refused since the previous status) after every plan, landing,
fall and refusal and at `status_rate`.

gait_generator appends footsteps to its queue, so the node never has more than `lookahead_steps` of its
own in flight: a new plan takes over after them. The behaviour: `hoap3_walk.follow.runner`.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from hoap3_walk.follow.node_parameters import PATH_FOLLOWER_PARAMETERS, apply, config_of, make_follower
from hoap3_walk.follow.runner import FollowRunner, GaitView, Output
from hoap3_walk.interfaces import convert
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.nodes.diagnostics import log_lines, publish_diagnostics
from hoap3_walk.nodes.params import declare_all, refuse_non_finite
from hoap3_walk.nodes.run import run
from hoap3_walk.resources import urdf_path
from hoap3_walk_msgs.msg import FootstepArray, GaitState, PathFollowerStatus


class PathFollowerNode(Node):
    """Walks `plan` with gait_generator's footsteps; see the module docstring for the topics."""

    def __init__(self) -> None:
        super().__init__("path_follower")
        values = declare_all(self, PATH_FOLLOWER_PARAMETERS)
        self.add_on_set_parameters_callback(refuse_non_finite)
        self.add_on_set_parameters_callback(self.on_parameters)
        follower, settings = make_follower(values)
        self.runner = FollowRunner(RobotModel.from_urdf(urdf_path()), follower, settings)
        self.add_post_set_parameters_callback(self.on_parameters_set)

        # the planner's latched plan, also when this node starts late; 10 deep, so that none of a burst of plans
        # goes unchecked (each is taken or refused with its reason on the status)
        self.create_subscription(
            Path,
            "plan",
            self.on_plan,
            QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE),
        )
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_robot_pose, 10)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 10)
        self.create_subscription(GaitState, "gait/state", self.on_gait_state, 200)
        self.footsteps_pub = self.create_publisher(FootstepArray, "footsteps", 10)
        self.status_pub = self.create_publisher(PathFollowerStatus, "path_follower/status", 10)
        self.create_timer(1.0 / values["status_rate"], self.on_timer)
        publish_diagnostics(self, self.runner.health)

    def values(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        """The node's parameter values (with pending overrides) by name."""
        values = {spec.name: self.get_parameter(spec.name).value for spec in PATH_FOLLOWER_PARAMETERS}
        return {**values, **(overrides or {})}

    def on_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Refuse settings the follower refuses (the ranges are the descriptors')."""
        try:
            config_of(self.values({p.name: p.value for p in parameters}))
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def on_parameters_set(self, parameters: list[Parameter]) -> None:
        """Tolerances and limits apply from the next re-planning on; the fall height and timeout at once."""
        apply(self.values(), self.runner.follower, self.runner.settings)

    def now(self) -> float:
        """Simulated time (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def publish(self, out: Output) -> None:
        """Publish the footsteps and statuses of `out`, and log its lines."""
        for frame, steps in out.footsteps:
            self.footsteps_pub.publish(convert.footstep_array(steps, frame, self.now()))
        for report in out.statuses:
            self.status_pub.publish(convert.follower_status_of_report(report))
        log_lines(self, out)

    def on_plan(self, msg: Path) -> None:
        """Follow a new plan (replacing the one being walked); an empty plan stops the walk."""
        poses = convert.plan_poses_of(msg)
        self.publish(self.runner.on_plan(msg.header.frame_id, poses, self.now(), time.monotonic()))

    def on_robot_pose(self, msg: PoseStamped) -> None:
        """The tracked base_link pose; a fall ends the walk."""
        p, q = msg.pose.position, msg.pose.orientation
        self.publish(
            self.runner.on_robot_pose(
                msg.header.frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), self.now(), time.monotonic()
            )
        )

    def on_joint_states(self, msg: JointState) -> None:
        """The measured joint angles (rad)."""
        self.publish(self.runner.on_joint_states(list(msg.name), list(msg.position), self.now(), time.monotonic()))

    def on_gait_state(self, msg: GaitState) -> None:
        """gait_generator's phase and landings: re-plan after each landing."""
        try:
            state = GaitView(
                msg.header.frame_id,
                convert.phase_name(msg),
                convert.planned_of(msg),
                convert.landed_of(msg),
                msg.fall_reason,
            )
        except ValueError as error:
            self.publish(self.runner.refuse(f"gait/state refused: {error}", self.now(), time.monotonic(), "gait/state"))
            return
        self.publish(self.runner.on_gait_state(state, self.now(), time.monotonic()))

    def on_timer(self) -> None:
        """The status period: a generator standing with the walk unfinished is given the rest; the status."""
        self.publish(self.runner.on_timer(self.now()))


def main(args: list[str] | None = None) -> int:
    """Run path_follower until Ctrl-C or SIGTERM."""
    return run(PathFollowerNode, args, name="path_follower")


if __name__ == "__main__":
    sys.exit(main())
