"""gait_generator: the walking gait generator of the paper's §III as a ROS 2 node.

Subscribes `cmd_vel` (geometry_msgs/Twist, or TwistStamped when `stamped` is true), `footsteps`
(hoap3_walk_msgs/FootstepArray in the generator's frame, `map` where it started: sole placements
appended to its queue; an empty array stops the walk; a bad array is refused whole),
`balance/com_offset` (geometry_msgs/Vector3Stamped: x, y offset of the CoM target in the support
sole's axes, m) and `balance/tilt` (std_msgs/Float64: leg-base tilt amplitude, rad), plus
`joint_states` and `tracking/robot_pose` once at start-up to know where the feet are, and
`interpolator/feeding` (std_msgs/Bool, latched): the walk's timeline starts only once the interpolator
feeds robot_sim (parameter `wait_for_interpolator`), so that no posture waits in its queue meanwhile.

Publishes one posture per `frame_interval` on `joint_targets` (hoap3_walk_msgs/PostureTarget: the 21
joints and `duration`, the time the interpolator takes to reach it: the paper's speed control;
header.stamp is the simulated time at which that move starts, so that the interpolator keeps the
gait's timeline exactly and `gait/state`'s stamps are when each posture is reached), `gait/state`
(hoap3_walk_msgs/GaitState, one per posture: phase, support, soles, ZMP reference, CoM, the footsteps
being taken and landed, balance mode, parameters, clips, adjustments and refused inputs, the velocity
command and what is walked of it; PHASE_FALLEN once fallen), `gait/footprints`
(visualization_msgs/MarkerArray: planned and landed footprints in `map`), `gait/envelope`
(hoap3_walk_msgs/VelocityEnvelope, latched: the velocities walked as commanded at the current step
timing; a cmd_vel beyond it is scaled onto its boundary, direction kept, and gait/state says so) and
`odom` (nav_msgs/Odometry, one per joint_states message it takes, stamped with its simulated time: the walk
odometry, `odom` -> `base_footprint`, from the support foot, the legs' forward kinematics and the gyro,
with its covariance; `odom` coincides with `map` where the walk started). It publishes no /tf (the
state publisher carries `odom` into the tree). The behaviour: `hoap3_walk.gait.runner`.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType, TimeJump
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, Float64
from visualization_msgs.msg import MarkerArray

from hoap3_walk.gait.commands import Velocity
from hoap3_walk.gait.envelope import VelocityEnvelope as Envelope
from hoap3_walk.gait.node_parameters import GAIT_GENERATOR_PARAMETERS, gait_runner
from hoap3_walk.gait.runner import Output
from hoap3_walk.interfaces import convert
from hoap3_walk.model.joints import JOINT_NAMES
from hoap3_walk.nodes.convert import footprint_markers, matrix_from_pose, seconds
from hoap3_walk.nodes.diagnostics import log_lines, publish_diagnostics
from hoap3_walk.nodes.params import declare_all, refuse_non_finite
from hoap3_walk.nodes.qos import LATCHED
from hoap3_walk.nodes.run import run
from hoap3_walk.nodes.sim_clock import on_clock_update
from hoap3_walk.resources import urdf_path
from hoap3_walk_msgs.msg import FootstepArray, GaitState, PostureTarget, VelocityEnvelope

FRAME = "map"  # the generator's world frame: map where it started (it drifts as the feet slip)
ODOM_FRAME, FOOTPRINT_FRAME = "odom", "base_footprint"  # the walk odometry's frames (REP-105, REP-120)


class GaitGeneratorNode(Node):
    """Turns velocity commands and footsteps into postures for the interpolator (see `gait.runner`)."""

    def __init__(self) -> None:
        super().__init__("gait_generator")
        values = declare_all(self, GAIT_GENERATOR_PARAMETERS)
        self.add_on_set_parameters_callback(refuse_non_finite)
        self.stamped = values["stamped"]
        self.runner = gait_runner(values, urdf_path())  # raises on a bad com_reference

        twist_type = TwistStamped if self.stamped else Twist
        self.create_subscription(twist_type, "cmd_vel", self.on_cmd_vel, 10)
        self.create_subscription(FootstepArray, "footsteps", self.on_footsteps, 10)
        self.create_subscription(Vector3Stamped, "balance/com_offset", self.on_com_offset, 10)
        self.create_subscription(Float64, "balance/tilt", self.on_tilt, 10)
        # 10 deep: a gait process that fell behind skips joint_states (the odometry uses those it takes) rather
        # than working off a backlog while its frames wait (0.5 s deep made the graph lag and fall in CI)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 10)
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_robot_pose, 10)
        self.create_subscription(Imu, "imu/data_raw", self.on_imu, 20)
        self.create_subscription(Bool, "interpolator/feeding", self.on_interpolator_feeding, LATCHED)
        self.targets_pub = self.create_publisher(PostureTarget, "joint_targets", 50)
        self.state_pub = self.create_publisher(GaitState, "gait/state", 10)
        self.footprints_pub = self.create_publisher(MarkerArray, "gait/footprints", 10)
        self.envelope_pub = self.create_publisher(VelocityEnvelope, "gait/envelope", LATCHED)
        self.odom_pub = self.create_publisher(Odometry, "odom", 20)
        self.publish_envelope(self.runner.envelope)
        if self.get_parameter("use_sim_time").value:
            self.jump_handle = on_clock_update(self, self.on_time_jump)  # not a timer: see sim_clock
        else:
            self.create_timer(values["frame_interval"], self.on_frame)
        # while the frame loop waits for the balance offset, simulated time stands still (the lockstep):
        # a wall-clock check ends the wait
        self.create_timer(0.05, self.on_wait_check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_post_set_parameters_callback(self.on_parameters)
        publish_diagnostics(self, lambda: self.runner.health(self.now()))

    # --- parameters ---------------------------------------------------------------------------------

    def on_parameters(self, parameters: list[Parameter]) -> None:
        """Apply changed parameters: `gait.*` to the walk in progress, the others to the runner's config."""
        self.publish(self.runner.set_parameters({p.name: p.value for p in parameters}))

    # --- inputs -------------------------------------------------------------------------------------

    def now(self) -> float:
        """Simulated time (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def publish(self, out: Output) -> None:
        """Publish the postures, states, footprints, envelopes and odometry of `out`, and log its lines.

        A posture's move starts at its header.stamp (zero: at once) and lasts its duration; a state is
        stamped with the simulated time its posture is reached; footprints are the landed (grey) and the
        planned (blue) soles in `map`; an envelope is stamped with the simulated time now.
        """
        for command in out.postures:
            msg = convert.posture_target_msg(JOINT_NAMES, command.q, start=command.start, duration=command.duration)
            self.targets_pub.publish(msg)
        for report in out.states:
            self.state_pub.publish(convert.gait_state_of_report(report, self.runner.generator.params, FRAME))
        for footprints in out.footprints:
            stamp = self.get_clock().now().to_msg()
            self.footprints_pub.publish(footprint_markers(footprints.landed, footprints.planned, stamp))
        for envelope in out.envelopes:
            self.publish_envelope(envelope)
        for estimate in out.odometry:
            self.odom_pub.publish(convert.odometry_msg(estimate, ODOM_FRAME, FOOTPRINT_FRAME))
        log_lines(self, out)

    def on_cmd_vel(self, msg) -> None:
        """Walk at the commanded velocity; bad commands are refused and change nothing."""
        twist = msg.twist if self.stamped else msg
        velocity = Velocity(twist.linear.x, twist.linear.y, twist.angular.z)
        self.publish(self.runner.on_cmd_vel(velocity, self.now(), time.monotonic()))

    def on_footsteps(self, msg: FootstepArray) -> None:
        """Queue explicit sole placements; an empty array stops the walk. A bad array is refused whole."""
        try:
            steps = convert.footsteps_of(msg, FRAME)
        except ValueError as error:
            self.publish(self.runner.refuse(f"footsteps refused: {error}", time.monotonic(), "footsteps"))
            return
        self.publish(self.runner.on_footsteps(steps))

    def on_com_offset(self, msg: Vector3Stamped) -> None:
        """The balance controller's CoM offset (m, support-foot frame)."""
        offset = np.array([msg.vector.x, msg.vector.y])
        self.publish(self.runner.on_com_offset(offset, seconds(msg.header.stamp), self.now(), time.monotonic()))

    def on_tilt(self, msg: Float64) -> None:
        """The balance controller's leg-base tilt amplitude (rad)."""
        self.publish(self.runner.on_tilt(msg.data, time.monotonic()))

    def on_joint_states(self, msg: JointState) -> None:
        """The measured joints: the start posture, what is held after a fall, and the walk odometry."""
        joints = convert.joint_positions_of(msg)
        if joints is not None:  # names and positions that do not pair up: ignored
            self.publish(self.runner.on_joint_states(joints, seconds(msg.header.stamp), time.monotonic()))

    def on_robot_pose(self, msg: PoseStamped) -> None:
        """The tracked base pose: where the robot is, and its height for the fall detector."""
        self.runner.on_robot_pose(matrix_from_pose(msg.pose), self.now())

    def on_imu(self, msg: Imu) -> None:
        """The IMU feeds the fall detector."""
        a, w = msg.linear_acceleration, msg.angular_velocity
        self.runner.on_imu(seconds(msg.header.stamp), np.array([a.x, a.y, a.z]), np.array([w.x, w.y, w.z]))

    def on_interpolator_feeding(self, msg: Bool) -> None:
        """Whether the interpolator feeds robot_sim: the walk starts only then."""
        self.publish(self.runner.on_interpolator_feeding(msg.data, self.now(), time.monotonic()))

    def on_time_jump(self, jump: TimeJump) -> None:
        """A /clock update."""
        self.publish(self.runner.on_clock(self.now(), jump.delta.nanoseconds < 0, time.monotonic()))

    def on_frame(self) -> None:
        """A frame on the wall clock (use_sim_time false)."""
        self.publish(self.runner.on_frame(self.now(), time.monotonic()))

    def on_wait_check(self) -> None:
        """A wait for the balance offset that lasted balance_wait (wall): go on open loop."""
        self.publish(self.runner.on_wall_check(self.now(), time.monotonic()))

    def publish_envelope(self, envelope: Envelope) -> None:
        """The velocity envelope on gait/envelope (latched), stamped with the simulated time now."""
        self.envelope_pub.publish(convert.velocity_envelope_msg(envelope, max(self.now(), 0.0)))


def main(args: list[str] | None = None) -> int:
    """Run gait_generator until Ctrl-C or SIGTERM."""
    return run(GaitGeneratorNode, args, name="gait_generator")


if __name__ == "__main__":
    sys.exit(main())
