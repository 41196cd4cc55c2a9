"""balance_controller: balance control from the foot pressure sensors (the paper's §IV).

Subscribes `foot_pressure` (hoap3_walk_msgs/FootPressure: the 8 FSR forces, N, stamped with the
sample's simulated time), `joint_states` and `tracking/robot_pose` (the FSR sites are placed by forward
kinematics of the encoders on the tracked base pose, in `map`) and `gait/state` (hoap3_walk_msgs/
GaitState: the CoP reference, i.e. the generator's ZMP reference stamped with the time its posture is
reached, its support foot and its soles, in the generator's frame).

Publishes, once per foot_pressure sample (100 Hz of simulated time by default), stamped with the sample's
time: `cop` and `cop/reference` (geometry_msgs/PointStamped in `map`), `balance/com_offset`
(geometry_msgs/Vector3Stamped: the CoM offset, m, in the measured support sole's axes, header.frame_id
`l_sole` or `r_sole`; `base_footprint` in double support) and `balance/tilt` (std_msgs/Float64: the
leg-base tilt's overshoot angle, rad). gait_generator applies both; without this node it walks open
loop and says so. What is kept, compared and refused: `hoap3_walk.balance.loop`.
"""

from __future__ import annotations

import math
import sys
import time

from geometry_msgs.msg import PointStamped, PoseStamped, Vector3Stamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from hoap3_walk.balance.controller import BalanceGains
from hoap3_walk.balance.loop import MAX_REFERENCE_DELAY, BalanceLoop, BalanceStep, Output, Reference
from hoap3_walk.interfaces import convert
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare
from hoap3_walk.nodes.run import run
from hoap3_walk.resources import urdf_path
from hoap3_walk_msgs.msg import FootPressure, GaitState

GAIN_PARAMETERS = ("kp", "kd", "max_offset", "max_tilt", "cop_cutoff", "enable_offset", "enable_tilt")


class BalanceController(Node):
    """CoP from the FSRs, PD CoM offset, leg-base tilt amplitude (see `hoap3_walk.balance.loop`)."""

    def __init__(self) -> None:
        super().__init__("balance_controller")
        defaults = BalanceGains()
        declare(self, "kp", defaults.kp, "CoM offset per CoP error (m/m)", 0.0, 5.0)
        declare(self, "kd", defaults.kd, "CoM offset per CoP error rate (m per m/s)", 0.0, 1.0)
        declare(self, "max_offset", defaults.max_offset, "largest CoM offset per axis (m)", 0.0, 0.035)
        declare(self, "max_tilt", defaults.max_tilt, "leg-base tilt overshoot angle (rad)", 0.0, math.radians(10))
        declare(self, "cop_cutoff", defaults.cop_cutoff, "low-pass cut-off on the CoP error (Hz)", 0.1, 200.0)
        declare(self, "enable_offset", defaults.enable_offset, "CoM offset correction on")
        declare(self, "enable_tilt", defaults.enable_tilt, "leg-base tilt correction on")
        delay = declare(
            self,
            "reference_delay",
            0.0,
            "how long after the time a posture is planned for (its "
            "gait/state stamp, which the interpolator keeps to) its ZMP reference is compared with the "
            "measured CoP (s)",
            0.0,
            MAX_REFERENCE_DELAY,
        )
        self.loop = BalanceLoop(RobotModel.from_urdf(urdf_path()), self.read_gains({}), delay)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.create_subscription(FootPressure, "foot_pressure", self.on_pressure, 20)
        self.create_subscription(JointState, "joint_states", self.on_joints, 10)
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_pose, 10)
        self.create_subscription(GaitState, "gait/state", self.on_gait_state, 50)
        self.cop_pub = self.create_publisher(PointStamped, "cop", 20)
        self.reference_pub = self.create_publisher(PointStamped, "cop/reference", 20)
        self.offset_pub = self.create_publisher(Vector3Stamped, "balance/com_offset", 20)
        self.tilt_pub = self.create_publisher(Float64, "balance/tilt", 20)
        publish_diagnostics(self, self.loop.health)

    def read_gains(self, changes: dict) -> BalanceGains:
        """The gains of the node's parameters with `changes` applied."""
        values = {name: self.get_parameter(name).value for name in GAIN_PARAMETERS}
        values.update(changes)
        return BalanceGains(**values)

    def on_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Change gains at run time; values that `BalanceGains.check` refuses change nothing."""
        changes = {p.name: p.value for p in parameters if p.name in GAIN_PARAMETERS}
        reason = self.loop.set_gains(self.read_gains(changes)) if changes else None
        if reason:
            self.get_logger().warn(f"balance parameters refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def on_parameters_set(self, parameters: list[Parameter]) -> None:
        """reference_delay applies from the next sample (its range was checked by the descriptor)."""
        for parameter in parameters:
            if parameter.name == "reference_delay":
                self.loop.set_reference_delay(parameter.value)

    def publish(self, out: Output) -> None:
        """Publish the step of `out` and log its lines."""
        for line in out.warnings:
            self.get_logger().warn(line)
        for step in out.steps:
            self.publish_step(step)

    def publish_step(self, step: BalanceStep) -> None:
        """The CoP, its reference, the CoM offset and the tilt of one FSR sample, stamped with its time."""
        stamp = convert.time_msg(step.stamp)
        if step.cop is not None:
            self.cop_pub.publish(point(stamp, step.cop))
        if step.reference is not None:
            self.reference_pub.publish(point(stamp, step.reference))
        vector = Vector3Stamped()
        vector.header.stamp, vector.header.frame_id = stamp, step.offset_frame
        vector.vector.x, vector.vector.y = float(step.offset[0]), float(step.offset[1])
        self.offset_pub.publish(vector)
        self.tilt_pub.publish(Float64(data=float(step.tilt)))

    def on_joints(self, msg: JointState) -> None:
        """The encoders place the FSR sites (those of each sample's moment, by stamp)."""
        stamp = convert.seconds_of(msg.header.stamp)
        self.publish(self.loop.on_joint_states(list(msg.name), list(msg.position), time.monotonic(), stamp))

    def on_pose(self, msg: PoseStamped) -> None:
        """The tracked base pose."""
        p, q = msg.pose.position, msg.pose.orientation
        self.publish(
            self.loop.on_robot_pose(msg.header.frame_id, [p.x, p.y, p.z], [q.x, q.y, q.z, q.w], time.monotonic())
        )

    def on_gait_state(self, msg: GaitState) -> None:
        """Keep the generator's ZMP references with the times they apply to."""
        wall = time.monotonic()
        try:
            found = convert.gait_reference_of(msg)
        except ValueError as error:
            self.publish(self.loop.refuse("gait/state", str(error), wall))
            return
        stamp = convert.seconds_of(msg.header.stamp)
        if found is None:
            self.publish(self.loop.on_no_reference(stamp, wall))
        else:
            self.publish(self.loop.on_reference(stamp, Reference(found.zmp, found.support, found.soles), wall))

    def on_pressure(self, msg: FootPressure) -> None:
        """One control step per FSR sample."""
        wall = time.monotonic()
        try:
            forces = convert.foot_pressure_of(msg)
        except ValueError as error:
            self.publish(self.loop.refuse("foot_pressure", str(error), wall))
            return
        self.publish(self.loop.on_pressure(forces, convert.seconds_of(msg.header.stamp), wall))


def point(stamp, xy) -> PointStamped:
    """A floor point (m) in `map`."""
    msg = PointStamped()
    msg.header.stamp, msg.header.frame_id = stamp, "map"
    msg.point.x, msg.point.y = float(xy[0]), float(xy[1])
    return msg


def main(args: list[str] | None = None) -> int:
    """Run balance_controller until Ctrl-C or SIGTERM."""
    return run(BalanceController, args, name="balance_controller")


if __name__ == "__main__":
    sys.exit(main())
