"""balance_controller: balance control from the foot pressure sensors (the paper's §IV).

Subscribes `foot_pressure` (std_msgs/Float64MultiArray, the 8 FSR forces in N, l then r: front outer,
front inner, back outer, back inner), `joint_states` and `tracking/robot_pose` (the FSR sites are placed
by forward kinematics of the encoders on the tracked base pose) and `gait/state` (the CoP reference:
the generator's ZMP reference, stamped with the time it applies to, its support foot and its sole
poses). The reference is in the generator's frame, which drifts from `map` when the feet slip: it is
carried into `map` by the support sole (in double support the left one), placed where forward
kinematics measures that sole, so that the drift is never read as a CoP error.

Publishes, once per foot_pressure sample (100 Hz of simulated time by default): `cop` and
`cop/reference` (geometry_msgs/PointStamped in `map`), `balance/com_offset` (geometry_msgs/
Vector3Stamped: the CoM offset in the support foot's axes, m) and `balance/tilt` (std_msgs/Float64: the
leg-base tilt's overshoot angle, rad). gait_generator applies both; without this node it walks open
loop and says so.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, Vector3Stamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from hoap3_walk.balance.controller import BalanceGains, ComOffsetController, tilt_amplitude
from hoap3_walk.balance.cop import FSR_ORDER, reference_in_world, robot_cop
from hoap3_walk.gait.planar import Pose2D, mean_yaw
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.nodes.convert import matrix_from_pose, seconds
from hoap3_walk.nodes.params import declare
from hoap3_walk.nodes.spinning import spin
from hoap3_walk.resources import urdf_path

GAIN_PARAMETERS = ("kp", "kd", "max_offset", "max_tilt", "cop_cutoff", "enable_offset", "enable_tilt")


class BalanceController(Node):
    """CoP from the FSRs, PD CoM offset, leg-base tilt amplitude."""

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
        self.reference_delay = declare(self, "reference_delay", 0.0, "how long after the time a posture is planned "
                                       "for (its gait/state stamp, which the interpolator keeps to) its ZMP "
                                       "reference is compared with the measured CoP (s)", 0.0, 0.5)
        self.gains = self.read_gains({})
        self.controller = ComOffsetController(self.gains)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.model = RobotModel.from_urdf(urdf_path())
        self.joints: dict[str, float] | None = None
        self.base: np.ndarray | None = None
        # (time, reference, support side or None, generator soles): the gait/state of each posture
        self.references: deque[tuple[float, np.ndarray, str | None, dict[str, Pose2D]]] = deque(maxlen=200)
        self.create_subscription(Float64MultiArray, "foot_pressure", self.on_pressure, 20)
        self.create_subscription(JointState, "joint_states", self.on_joints, 10)
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_pose, 10)
        self.create_subscription(DiagnosticArray, "gait/state", self.on_gait_state, 50)
        self.cop_pub = self.create_publisher(PointStamped, "cop", 20)
        self.reference_pub = self.create_publisher(PointStamped, "cop/reference", 20)
        self.offset_pub = self.create_publisher(Vector3Stamped, "balance/com_offset", 20)
        self.tilt_pub = self.create_publisher(Float64, "balance/tilt", 20)

    def read_gains(self, changes: dict) -> BalanceGains:
        """The gains of the node's parameters with `changes` applied."""
        values = {name: self.get_parameter(name).value for name in GAIN_PARAMETERS}
        values.update(changes)
        return BalanceGains(**values)

    def on_parameters(self, parameters) -> SetParametersResult:
        """Change gains at run time; values that `BalanceGains.check` refuses change nothing."""
        changes = {p.name: p.value for p in parameters if p.name in GAIN_PARAMETERS}
        if not changes:
            return SetParametersResult(successful=True)
        gains = self.read_gains(changes)
        reason = gains.check()
        if reason:
            self.get_logger().warn(f"balance parameters refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self.gains = gains
        self.controller = ComOffsetController(gains)
        return SetParametersResult(successful=True)

    def on_joints(self, msg: JointState) -> None:
        """The encoders place the FSR sites."""
        if len(msg.name) == len(msg.position) and all(math.isfinite(v) for v in msg.position):
            self.joints = dict(zip(msg.name, msg.position, strict=True))

    def on_pose(self, msg: PoseStamped) -> None:
        """The tracked base pose."""
        self.base = matrix_from_pose(msg.pose)

    def on_gait_state(self, msg: DiagnosticArray) -> None:
        """Keep the generator's ZMP references with the times they apply to."""
        if not msg.status:
            return
        values = {kv.key: kv.value for kv in msg.status[0].values}
        try:
            reference = np.array([float(v) for v in values["zmp_reference"].split()])
            soles = {side: [float(v) for v in values[f"{side}_sole"].split()] for side in ("l", "r")}
        except (KeyError, ValueError):
            return  # a fallen robot's state (no reference), or not a gait_generator's
        support = values.get("support")
        numbers = [*reference, *soles["l"], *soles["r"]]
        if reference.shape == (2,) and all(len(v) == 3 for v in soles.values()) and np.all(np.isfinite(numbers)):
            self.references.append((seconds(msg.header.stamp), reference, support if support in ("l", "r") else None,
                                    {side: Pose2D(*v) for side, v in soles.items()}))

    def reference_at(self, time: float) -> tuple[np.ndarray, str | None, dict[str, Pose2D]] | None:
        """The gait state (reference, support, soles) that applies at `time`: the newest one stamped no later."""
        best = None
        for stamp, *state in self.references:
            if stamp <= time + 1e-6:
                best = tuple(state)
            else:
                break
        return best

    def on_pressure(self, msg: Float64MultiArray) -> None:
        """One control step per FSR sample."""
        forces = np.asarray(msg.data, dtype=float)
        if forces.shape != (len(FSR_ORDER),) or not np.all(np.isfinite(forces)):
            self.get_logger().warn(f"foot_pressure refused: need {len(FSR_ORDER)} finite forces",
                                   throttle_duration_sec=2.0)
            return
        if self.joints is None or self.base is None:
            return
        now = self.get_clock().now()
        time = now.nanoseconds * 1e-9
        poses = self.model.link_poses(self.joints, self.base)
        cop = robot_cop(forces, poses)
        # The CoP answers the posture that is being executed, which left the generator reference_delay ago.
        found = self.reference_at(time - self.get_parameter("reference_delay").value)
        reference, yaw = None, 0.0
        if found is not None:
            planned, support, soles = found
            measured = {side: Pose2D.from_matrix(poses[f"{side}_sole"]) for side in ("l", "r")}
            anchor = support or "l"  # a sole on the floor
            reference = reference_in_world(planned, soles[anchor], measured[anchor])
            # the error in the support foot's axes as the robot stands (the generator turns it back with its own)
            yaw = measured[support].yaw if support else mean_yaw(measured["l"].yaw, measured["r"].yaw)
        offset = self.controller.update(time, cop, reference, yaw)
        stamp = now.to_msg()
        if cop is not None:
            self.cop_pub.publish(self.point(stamp, cop))
        if reference is not None:
            self.reference_pub.publish(self.point(stamp, reference))
        vector = Vector3Stamped()
        vector.header.stamp, vector.header.frame_id = stamp, "support_foot"
        vector.vector.x, vector.vector.y = float(offset[0]), float(offset[1])
        self.offset_pub.publish(vector)
        self.tilt_pub.publish(Float64(data=tilt_amplitude(self.gains)))

    @staticmethod
    def point(stamp, xy: np.ndarray) -> PointStamped:
        """A floor point in `map`."""
        msg = PointStamped()
        msg.header.stamp, msg.header.frame_id = stamp, "map"
        msg.point.x, msg.point.y = float(xy[0]), float(xy[1])
        return msg


def main(args: list[str] | None = None) -> None:
    """Run balance_controller until Ctrl-C."""
    rclpy.init(args=args)
    node = None
    try:
        node = BalanceController()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
