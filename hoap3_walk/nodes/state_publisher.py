"""state_publisher: live `/tf` and `/tf_static` (tf2_msgs/TFMessage), as robot_state_publisher publishes them.

Subscribes `joint_states` (sensor_msgs/JointState), `tracking/robot_pose` (geometry_msgs/PoseStamped,
base_link in `map`) and `robot_description` (std_msgs/String, latched: the URDF; until it comes, the
packaged HOAP-3 or parameter `urdf_file`). Publishes, at each joint_states message and stamped with
its stamp (simulated time), `/tf` with every movable joint and `map -> odom -> base_footprint ->
base_link`; and `/tf_static` (transient local, depth 1) with every fixed joint, again whenever the
robot_description changes. With the gait's walk odometry on `odom` (nav_msgs/Odometry),
`odom -> base_footprint` is the odometry's and `map -> odom` its drift against the tracked pose,
both at the odometry's stamp, in the next joint_states' `/tf` message; without it `odom` is `map`.
The behaviour is `hoap3_walk.live.state.StateTransforms` (see there for the frames).

Bad input (a NaN position, names and positions of different lengths, a pose in another frame, a URDF
that does not parse) is logged at most once a second per reason and changes nothing.
"""

from __future__ import annotations

import sys
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from hoap3_walk.diagnostics import Health, Level
from hoap3_walk.interfaces.convert import tf_message
from hoap3_walk.live.state import STATE_PUBLISHER_PARAMETERS, StateTransforms
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import UrdfError, parse_urdf
from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.qos import LATCHED
from hoap3_walk.nodes.run import START_ERRORS, run
from hoap3_walk.resources import urdf_path
from hoap3_walk.throttle import LogThrottle

# tf2's own profiles (tf2_ros TransformBroadcaster / StaticTransformBroadcaster)
TF_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
TF_STATIC_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class StatePublisher(Node):
    """joint_states + URDF + tracked pose -> /tf, /tf_static."""

    def __init__(self) -> None:
        super().__init__("state_publisher")
        urdf = declare_all(self, STATE_PUBLISHER_PARAMETERS)["urdf_file"]
        try:
            model = RobotModel.from_urdf(urdf or urdf_path())
        except UrdfError as error:
            raise ValueError(f"urdf_file {urdf!r}: {error}") from None
        self.state = StateTransforms(model)
        self.description = ""
        self.static_sent = False
        self.throttle = LogThrottle(period=1.0)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", TF_QOS)
        self.static_pub = self.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        publish_diagnostics(self, lambda: Health(Level.OK, "publishing /tf from joint_states and tracking"))
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 100)
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_robot_pose, 100)
        self.create_subscription(Odometry, "odom", self.on_odometry, 100)
        self.create_subscription(String, "robot_description", self.on_description, LATCHED)

    def warn(self, key: str, text: str) -> None:
        """A refused input, at most once a second per kind."""
        if self.throttle.admit(key, time.monotonic()):
            self.get_logger().warning(text)

    def on_description(self, msg: String) -> None:
        """A new URDF: a new kinematic tree, /tf_static again."""
        if msg.data == self.description:
            return
        self.description = msg.data
        try:
            model = RobotModel(parse_urdf(msg.data, "robot_description"))
            self.state = self.state.replace_model(model)
        except (UrdfError, ValueError) as error:
            self.warn("description", f"robot_description refused, keeping the previous model: {error}")
            return
        self.static_sent = False
        self.get_logger().info(
            f"robot model from robot_description ({model.urdf.name!r}, {len(model.joint_names)} joints)"
        )

    def on_robot_pose(self, msg: PoseStamped) -> None:
        """The tracked base_link pose, for odom -> base_footprint -> base_link."""
        p, q = msg.pose.position, msg.pose.orientation
        try:
            self.state.on_robot_pose(msg.header.frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
        except ValueError as error:
            self.warn("pose", f"tracking/robot_pose refused: {error}")

    def on_odometry(self, msg: Odometry) -> None:
        """The walk odometry, for odom -> base_footprint (and map -> odom, its drift)."""
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        try:
            self.state.on_odometry(
                msg.header.frame_id, msg.child_frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), stamp
            )
        except ValueError as error:
            self.warn("odometry", f"odom refused: {error}")

    def on_joint_states(self, msg: JointState) -> None:
        """One /tf message per joint_states message, with its stamp."""
        stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        try:
            transforms = self.state.on_joint_states(list(msg.name), list(msg.position), stamp)
        except ValueError as error:
            self.warn("joints", f"joint_states refused: {error}")
            return
        if self.state.unknown_joints:
            self.warn(
                "unknown",
                f"joint_states names joints the model does not have (ignored): "
                f"{', '.join(sorted(self.state.unknown_joints))}",
            )
        if not self.static_sent:
            self.static_pub.publish(tf_message(self.state.static_transforms(stamp)))
            self.static_sent = True
        self.tf_pub.publish(tf_message(transforms))


def main(args: list[str] | None = None) -> int:
    """Run state_publisher until Ctrl-C or SIGTERM."""
    return run(StatePublisher, args, name="state_publisher", errors=(*START_ERRORS, UrdfError))


if __name__ == "__main__":
    sys.exit(main())
