"""gait_generator: the walking gait generator of the paper's §III as a ROS 2 node.

Subscribes `cmd_vel` (geometry_msgs/Twist, or TwistStamped when `stamped` is true), `footsteps`
(nav_msgs/Path in `map`: each pose is a sole placement, its header.frame_id `l_sole` or `r_sole` says
which foot), `balance/com_offset` (geometry_msgs/Vector3Stamped: x, y offset of the CoM target in the
support foot's frame, m) and `balance/tilt` (std_msgs/Float64: leg-base tilt amplitude, rad), plus
`joint_states` and `tracking/robot_pose` once at start-up to know where the feet are.

Publishes one posture per `frame_interval` on `joint_targets` (trajectory_msgs/JointTrajectory: the
21 joints, one point whose time_from_start is the time the interpolator takes to reach it: the
paper's step-size speed control; header.stamp is the simulated time at which that move starts, so
that the interpolator keeps the gait's timeline exactly and `gait/state`'s stamps are when each
posture is reached), `gait/state` (diagnostic_msgs/DiagnosticArray, one status "gait"
with phase, support foot, parameters, clips and adjustments) and `gait/footprints`
(visualization_msgs/MarkerArray: planned and landed footprints in `map`).
"""

from __future__ import annotations

import math
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType, TimeJump
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from hoap3_walk.balance.fall import FallDetector
from hoap3_walk.gait.commands import Velocity, check_velocity, parameters_for
from hoap3_walk.gait.footsteps import FOOT_LENGTH, FOOT_WIDTH, Footstep, foot_centre
from hoap3_walk.gait.generator import GaitGenerator, GeneratorConfig, Phase, Posture
from hoap3_walk.gait.parameters import RANGES, GaitParameters
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.model.joints import JOINT_NAMES, joint_table
from hoap3_walk.nodes.convert import matrix_from_pose, pose_from_matrix, seconds
from hoap3_walk.nodes.params import declare, refuse_non_finite
from hoap3_walk.nodes.sim_clock import on_clock_update
from hoap3_walk.nodes.spinning import spin
from hoap3_walk.realtime.frame_schedule import FrameSchedule
from hoap3_walk.resources import urdf_path

BALANCE_TIMEOUT = 0.5  # s of sim time without balance messages before the gait says it is open loop
START_DELAY = 0.1  # s: the first posture's move starts this long after the generator starts, beyond the
# interpolator's lead (at most 8 batches of 10 ms), so that the timeline starts on time


class GaitGeneratorNode(Node):
    """Turns velocity commands and footsteps into postures for the interpolator."""

    def __init__(self) -> None:
        super().__init__("gait_generator")
        interval = declare(self, "frame_interval", 0.01, "time between postures (s); the paper used 60 fps",
                           0.005, 0.05, read_only=True)
        mode = declare(self, "com_reference", "preview", "CoM reference: 'static' (the paper: over the support "
                       "foot) or 'preview' (ZMP preview control)", read_only=True)
        self.stamped = declare(self, "stamped", False, "cmd_vel is TwistStamped (Nav2 in Jazzy) instead of Twist",
                               read_only=True)
        self.lead = declare(self, "lead_time", 0.03, "how far ahead of the simulated clock postures are sent (s): "
                            "the interpolator's queue absorbs scheduling hiccups", 0.0, 1.0)
        self.max_feedback_age = declare(self, "max_feedback_age", 0.06, "balance offsets older than this (s of sim "
                                        "time, counted to when the posture is reached) are not applied; at least "
                                        "a frame and a sensor period plus margins, or every posture would wait",
                                        0.04, 1.0)
        self.balance_wait = declare(self, "balance_wait", 1.0, "lockstep with balance_controller: while it runs, "
                                    "a posture waits for an offset measured at most max_feedback_age before it is "
                                    "reached, for up to this wall time (s; then the gait goes on open loop); 0: "
                                    "never wait", 0.0, 10.0)
        self.stale_feedback = 0
        self.offset_stamp = -math.inf  # sim time (s) of the balance offset in use
        self.waiting_since: float | None = None  # wall time the frame loop began to wait for an offset
        self.balance_timed_out = False  # balance_controller did not answer within balance_wait
        self.held: np.ndarray | None = None  # the posture held after a fall
        self.cmd_timeout = declare(self, "cmd_timeout", 0.5, "seconds without cmd_vel before the robot stops",
                                   0.05, 10.0)
        defaults = GaitParameters()
        for name, bounds in RANGES.items():
            declare(self, f"gait.{name}", float(getattr(defaults, name)), f"{bounds.description} ({bounds.unit})",
                    bounds.low, bounds.high)
        self.add_on_set_parameters_callback(refuse_non_finite)
        if mode not in ("static", "preview"):
            raise ValueError(f"com_reference must be 'static' or 'preview', not {mode!r}")
        self.generator = GaitGenerator(GeneratorConfig(frame_interval=interval, com_reference=mode),
                                       self.gait_parameters())
        self.ready = False
        self.joints: dict[str, float] | None = None
        self.base: np.ndarray | None = None
        self.last_cmd_time: float | None = None
        self.last_balance_time: float | None = None
        self.velocity = Velocity(0.0, 0.0, 0.0)
        self.landed: list[Footstep] = []
        self.clock_origin: float | None = None  # sim time at which the generator's time was zero
        self.messages: list[str] = []

        twist_type = TwistStamped if self.stamped else Twist
        self.create_subscription(twist_type, "cmd_vel", self.on_cmd_vel, 10)
        self.create_subscription(Path, "footsteps", self.on_footsteps, 10)
        self.create_subscription(Vector3Stamped, "balance/com_offset", self.on_com_offset, 10)
        self.create_subscription(Float64, "balance/tilt", self.on_tilt, 10)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 10)
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_robot_pose, 10)
        self.create_subscription(Imu, "imu/data_raw", self.on_imu, 20)
        self.falls = FallDetector()
        table = joint_table(urdf_path())
        self.lower, self.upper = np.array([j.lower for j in table]), np.array([j.upper for j in table])
        self.targets_pub = self.create_publisher(JointTrajectory, "joint_targets", 50)
        self.state_pub = self.create_publisher(DiagnosticArray, "gait/state", 10)
        self.footprints_pub = self.create_publisher(MarkerArray, "gait/footprints", 10)
        self.frames = FrameSchedule(interval)  # when driven by /clock
        if self.get_parameter("use_sim_time").value:
            self.jump_handle = on_clock_update(self, self.on_time_jump)  # not a timer: see sim_clock
        else:
            self.create_timer(interval, self.on_frame)
        # while the frame loop waits for the balance offset, simulated time stands still (the lockstep):
        # a wall-clock check ends the wait
        self.create_timer(0.05, self.on_wait_check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self.on_parameters)

    # --- parameters ---------------------------------------------------------------------------------

    def gait_parameters(self, overrides: dict[str, float] | None = None) -> GaitParameters:
        """The gait parameters of the node's `gait.*` parameters (with pending overrides)."""
        values = {name: self.get_parameter(f"gait.{name}").value for name in RANGES}
        values.update(overrides or {})
        return GaitParameters(**values)

    def on_parameters(self, parameters) -> object:
        """Apply changed `gait.*` parameters to the walk in progress."""
        from rcl_interfaces.msg import SetParametersResult

        overrides = {p.name[5:]: p.value for p in parameters if p.name.startswith("gait.")}
        if overrides:
            base = self.gait_parameters(overrides)
            self.generator.set_parameters(parameters_for(self.velocity, base) if not self.velocity.is_zero else base)
        return SetParametersResult(successful=True)

    # --- inputs -------------------------------------------------------------------------------------

    def now(self) -> float:
        """Simulated time (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_cmd_vel(self, msg) -> None:
        """Walk at the commanded velocity; bad commands are refused and change nothing."""
        twist = msg.twist if self.stamped else msg
        velocity = Velocity(twist.linear.x, twist.linear.y, twist.angular.z)
        reason = check_velocity(velocity)
        if reason:
            self.get_logger().warn(reason, throttle_duration_sec=1.0)
            self.messages.append(reason)
            return
        self.last_cmd_time = self.now()
        if velocity == self.velocity:
            return
        self.velocity = velocity
        if velocity.is_zero:
            self.generator.request_stop()
        else:
            self.generator.set_parameters(parameters_for(velocity, self.gait_parameters()))

    def on_footsteps(self, msg: Path) -> None:
        """Queue explicit sole placements; an empty path stops the walk. A bad path is refused whole."""
        steps = []
        for i, stamped in enumerate(msg.poses):
            side = {"l_sole": "l", "r_sole": "r"}.get(stamped.header.frame_id)
            p = stamped.pose
            values = [p.position.x, p.position.y, p.orientation.z, p.orientation.w]
            if side is None or not all(math.isfinite(v) for v in values):
                reason = (f"footsteps refused: pose {i} needs header.frame_id 'l_sole' or 'r_sole' and finite "
                          f"numbers (got {stamped.header.frame_id!r})")
                self.get_logger().warn(reason)
                self.messages.append(reason)
                return
            steps.append(Footstep(side, Pose2D.from_matrix(matrix_from_pose(p))))
        if not steps:
            self.generator.request_stop()
            return
        self.velocity = Velocity(0.0, 0.0, 0.0)
        self.last_cmd_time = None
        self.generator.add_footsteps(steps)

    def on_com_offset(self, msg: Vector3Stamped) -> None:
        """The balance controller's CoM offset (m, support-foot frame)."""
        offset = np.array([msg.vector.x, msg.vector.y])
        if not np.all(np.isfinite(offset)) or np.max(np.abs(offset)) > FOOT_LENGTH / 2:
            self.get_logger().warn(f"balance/com_offset refused: {offset} is not finite or beyond the foot",
                                   throttle_duration_sec=1.0)
            return
        # Feedback that is old by the time the posture it shapes is reached destabilises the robot (a
        # 50 ms loop delay already does at 0.1 m/s): late offsets are dropped (and the next posture waits
        # for a fresh one, see produce).
        if self.next_reached() - seconds(msg.header.stamp) > self.max_feedback_age:
            self.stale_feedback += 1
            return
        self.generator.com_offset = offset
        self.last_balance_time = self.now()
        self.offset_stamp = seconds(msg.header.stamp)
        self.stale_feedback = 0
        self.balance_timed_out = False
        if self.waiting_since is not None:
            self.produce()  # the posture that waited for this offset

    def on_tilt(self, msg: Float64) -> None:
        """The balance controller's leg-base tilt amplitude (rad)."""
        if not math.isfinite(msg.data) or abs(msg.data) > math.radians(10.0):
            self.get_logger().warn(f"balance/tilt refused: {msg.data} rad", throttle_duration_sec=1.0)
            return
        self.generator.tilt_amplitude = msg.data

    def on_joint_states(self, msg: JointState) -> None:
        """Remember the measured joints: the start posture, and what is held after a fall."""
        if len(msg.name) == len(msg.position) and all(math.isfinite(v) for v in msg.position):
            self.joints = dict(zip(msg.name, msg.position, strict=True))

    def on_robot_pose(self, msg: PoseStamped) -> None:
        """Remember the base pose; its height feeds the fall detector."""
        base = matrix_from_pose(msg.pose)
        if self.falls.fallen and self.base is not None and np.linalg.norm(base[:3, 3] - self.base[:3, 3]) > 0.05:
            # a jump no body makes in 10 ms: robot_sim's reset. Hold the posture it stands in now, and let
            # the tilt filter start again from the accelerometer (the gyro did not see the jump).
            self.held = None
            self.falls.up, self.falls.last_time = None, None
        self.base = base
        self.falls.update_height(self.now(), float(self.base[2, 3]))

    def on_imu(self, msg: Imu) -> None:
        """The IMU feeds the fall detector."""
        a, w = msg.linear_acceleration, msg.angular_velocity
        self.falls.update_imu(seconds(msg.header.stamp), np.array([a.x, a.y, a.z]), np.array([w.x, w.y, w.z]))

    # --- the frame loop -----------------------------------------------------------------------------

    def start(self) -> None:
        """Put the generator's feet where the robot's are (forward kinematics of the measured joints)."""
        model = self.generator.model
        poses = model.link_poses(self.joints, self.base)
        left, right = (Pose2D.from_matrix(poses[f"{s}_sole"]) for s in ("l", "r"))
        com = model.centre_of_mass(self.joints, self.base)
        self.generator.reset(left, right, root_height=float(self.base[2, 3]), com_xy=com[:2])
        self.ready = True
        self.get_logger().info(f"standing with soles at {left} and {right}")

    def on_time_jump(self, jump: TimeJump) -> None:
        """A /clock update: run the frame when one is due (a clock gone back starts the schedule again)."""
        if self.frames.due(self.now(), went_back=jump.delta.nanoseconds < 0):
            self.on_frame()

    def on_frame(self) -> None:
        """Produce and publish the next posture (after a fall: hold the measured one, send no steps)."""
        now = self.now()
        if self.falls.fallen:
            if self.ready:
                self.get_logger().error(f"fall detected ({self.falls.reason}): no more steps; call robot_sim's "
                                        "reset to stand the robot up")
                self.ready = False
                self.velocity = Velocity(0.0, 0.0, 0.0)
            self.hold_measured()
            self.publish_fallen()
            return
        self.held = None
        if not self.ready:
            if self.joints is None or self.base is None:
                return
            self.start()
            self.clock_origin = None
        if self.last_cmd_time is not None and now - self.last_cmd_time > self.cmd_timeout and not self.velocity.is_zero:
            self.get_logger().info("no cmd_vel for cmd_timeout: stopping")
            self.velocity = Velocity(0.0, 0.0, 0.0)
            self.generator.request_stop()
        if self.clock_origin is None:
            self.clock_origin = now + START_DELAY - self.generator.time
        self.produce()

    def next_reached(self) -> float:
        """Simulated time (s) at which the next posture will be reached (before the walk: a lead from now)."""
        if self.clock_origin is None:
            return self.now() + self.lead
        return self.clock_origin + self.generator.time + self.generator.config.frame_interval

    def balance_live(self) -> bool:
        """Whether balance_controller's offsets are coming (and answered in time when last waited for)."""
        return (self.last_balance_time is not None and self.now() - self.last_balance_time < BALANCE_TIMEOUT
                and not self.balance_timed_out)

    def on_wait_check(self) -> None:
        """A wait for the balance offset that lasted balance_wait (wall): go on open loop."""
        if self.waiting_since is not None and time.monotonic() - self.waiting_since >= self.balance_wait:
            self.get_logger().warn(f"no balance offset within balance_wait = {self.balance_wait:g} s: walking on "
                                   "open loop", throttle_duration_sec=5.0)
            self.balance_timed_out = True
            self.produce()

    def produce(self) -> None:
        """Publish the postures due: `lead_time` ahead of the clock, each after its balance offset.

        With balance_controller running, a posture is made only once an offset measured at most
        max_feedback_age before the posture is reached has come (the loop's delay is then the same
        whatever the machine's load: the lockstep of robot_sim and the interpolator waits with it).
        """
        if not self.ready or self.clock_origin is None or self.falls.fallen:
            return
        now = self.now()
        balance_live = self.balance_live()
        if not balance_live:
            self.generator.com_offset = np.zeros(2)
            self.generator.tilt_amplitude = 0.0
        self.waiting_since = None
        # Postures run `lead_time` ahead of the clock; at most a few per call so a stall does not burst.
        for _ in range(5):
            if self.generator.time >= now - self.clock_origin + self.lead:
                break
            stale = self.offset_stamp < self.next_reached() - self.max_feedback_age
            if balance_live and self.balance_wait > 0 and stale:
                self.waiting_since = self.waiting_since or time.monotonic()
                break
            posture = self.generator.step()
            self.publish_posture(posture)
            if posture.landed is not None:
                self.landed = [*self.landed[-39:], posture.landed]
            self.publish_state(posture, balance_live)
            if posture.landed is not None or round(posture.time / self.generator.config.frame_interval) % 10 == 0:
                self.publish_footprints(posture)

    def hold_measured(self) -> None:
        """Command the measured posture, so the interpolator follows the robot instead of fighting it."""
        if self.joints is None:
            return
        msg = JointTrajectory(joint_names=list(JOINT_NAMES))  # stamp zero: as soon as possible
        if self.held is None:  # fixed from the fall on: re-measuring it every frame lets it sag
            self.held = np.clip([self.joints[n] for n in JOINT_NAMES], self.lower, self.upper)  # encoders overshoot
        msg.points = [JointTrajectoryPoint(positions=self.held.tolist(),
                                           time_from_start=Duration(seconds=self.generator.config.frame_interval
                                                                    ).to_msg())]
        self.targets_pub.publish(msg)

    def publish_fallen(self) -> None:
        """gait/state while fallen."""
        values = [KeyValue(key="phase", value="fallen"), KeyValue(key="reason", value=self.falls.reason),
                  KeyValue(key="steps", value=str(self.generator.steps_taken))]
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name="gait", hardware_id="hoap3",
                                  message=f"fallen: {self.falls.reason}", values=values)
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.state_pub.publish(msg)

    def publish_posture(self, posture: Posture) -> None:
        """One posture on joint_targets: the move to it starts at header.stamp and lasts time_from_start."""
        msg = JointTrajectory(joint_names=list(JOINT_NAMES))
        msg.header.stamp = Time(seconds=self.clock_origin + posture.time - posture.duration).to_msg()
        msg.points = [JointTrajectoryPoint(positions=posture.q.tolist(),
                                           time_from_start=Duration(seconds=posture.duration).to_msg())]
        self.targets_pub.publish(msg)

    def publish_state(self, posture: Posture, balance_live: bool) -> None:
        """Phase, support, parameters, and every clip and adjustment (never silent)."""
        p = self.generator.params
        values = {"phase": posture.phase.value, "support": posture.support, "steps": str(self.generator.steps_taken),
                  "balance": "closed loop" if balance_live else (
                      "open loop (no balance_controller)" if not self.stale_feedback
                      else f"open loop (balance_controller late: {self.stale_feedback} offsets dropped)"),
                  "com_iterations": str(posture.com_iterations),
                  "com_target": f"{posture.com_target[0]:.4f} {posture.com_target[1]:.4f}",
                  "com": f"{posture.com[0]:.4f} {posture.com[1]:.4f} {posture.com[2]:.4f}",
                  "progress": f"{posture.progress:.3f}"}
        if posture.zmp_reference is not None:
            values["zmp_reference"] = f"{posture.zmp_reference[0]:.4f} {posture.zmp_reference[1]:.4f}"
        support = posture.support if posture.support in ("l", "r") else None
        yaw = posture.feet[support].yaw if support else posture.feet["l"].interpolate(posture.feet["r"], 0.5).yaw
        values["support_yaw"] = f"{yaw:.4f}"
        for side in ("l", "r"):  # the generator's soles (its frame; the balance node anchors the reference on them)
            sole = posture.feet[side]
            values[f"{side}_sole"] = f"{sole.x:.5f} {sole.y:.5f} {sole.yaw:.5f}"
        for name in RANGES:
            values[f"param.{name}"] = f"{getattr(p, name):.4g}"
        for clip in posture.clips:
            values[f"clip.{clip.parameter}"] = f"asked {clip.asked:.4g} given {clip.given:.4g}: {clip.reason}"
        for adjustment in posture.adjustments:
            values[f"adjust.{adjustment.kind}"] = f"{adjustment.amount:g}: {adjustment.reason}"
        for message in self.messages:
            values.setdefault("refused", message)
        self.messages.clear()
        if posture.planned is not None:
            values["planned"] = f"{posture.planned.side} {posture.planned.pose.x:.4f} {posture.planned.pose.y:.4f} " \
                                f"{posture.planned.pose.yaw:.4f}"
        if posture.landed is not None:
            values["landed"] = f"{posture.landed.side} {posture.landed.pose.x:.4f} {posture.landed.pose.y:.4f} " \
                               f"{posture.landed.pose.yaw:.4f}"
        level = DiagnosticStatus.OK
        if posture.clips or posture.adjustments:
            level = DiagnosticStatus.WARN
        if posture.ik_failed:
            level = DiagnosticStatus.ERROR
        status = DiagnosticStatus(level=level, name="gait", hardware_id="hoap3",
                                  message=posture.phase.value if posture.phase is not Phase.SWING
                                  else f"swing, support {posture.support}",
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        # stamped with the simulated time at which this posture is reached (the interpolator keeps to it)
        msg.header.stamp = Time(seconds=self.clock_origin + posture.time).to_msg()
        self.state_pub.publish(msg)

    def publish_footprints(self, posture: Posture) -> None:
        """Landed footprints (grey) and the planned one (blue) as foot-sized boxes in `map`."""
        markers = MarkerArray()
        stamp = self.get_clock().now().to_msg()
        shown = [("landed", s) for s in self.landed]
        if posture.planned is not None:
            shown.append(("planned", posture.planned))
        markers.markers.append(Marker(action=Marker.DELETEALL))
        for i, (kind, step) in enumerate(shown):
            centre = foot_centre(step.side, step.pose)
            marker = Marker(ns=kind, id=i, type=Marker.CUBE, action=Marker.ADD)
            marker.header.stamp, marker.header.frame_id = stamp, "map"
            marker.pose = pose_from_matrix(centre.matrix(0.002))
            marker.scale.x, marker.scale.y, marker.scale.z = FOOT_LENGTH, FOOT_WIDTH, 0.004
            marker.color.a = 0.8
            marker.color.r, marker.color.g, marker.color.b = (0.2, 0.4, 1.0) if kind == "planned" else (0.5, 0.5, 0.5)
            markers.markers.append(marker)
        self.footprints_pub.publish(markers)


def main(args: list[str] | None = None) -> None:
    """Run gait_generator until Ctrl-C."""
    rclpy.init(args=args)
    node = None
    try:
        node = GaitGeneratorNode()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
