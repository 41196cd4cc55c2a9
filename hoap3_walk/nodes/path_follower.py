"""path_follower: path execution (§VII) as a ROS 2 node, feeding footsteps to gait_generator.

Subscribes `plan` (nav_msgs/Path in `map`, as the planner publishes it: the positions are the path, the
last pose's orientation is the goal heading, a zero quaternion asks for none; an empty path stops the
walk), `tracking/robot_pose` (geometry_msgs/PoseStamped, base_link in `map`), `joint_states` (for the
soles by forward kinematics from the tracked base) and `gait/state` (diagnostic_msgs/DiagnosticArray from
gait_generator: phase, and the footstep that landed; phase `fallen` ends the walk as a fall does).

Publishes `footsteps` (nav_msgs/Path: sole placements in gait_generator's frame, each pose's
header.frame_id `l_sole` or `r_sole`; an empty path stops the walk) a few steps ahead at a time
(`lookahead_steps`), planned again after every landing from the tracked feet, and
`path_follower/status` (diagnostic_msgs/DiagnosticArray, one status "path_follower": state idle /
walking / reached / failed, reason, progress along the path, remaining, cross-track and heading error,
distance to the goal, steps landed and still planned, the last refused input).

gait_generator appends footsteps to its queue, so the node never has more than `lookahead_steps` of its
own in flight: a new plan takes over after them.
"""

from __future__ import annotations

import math

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hoap3_walk.follow.follower import Command, FollowState, PathFollower
from hoap3_walk.follow.limits import StepLimits
from hoap3_walk.follow.steps import FollowConfig
from hoap3_walk.gait.footsteps import Footstep, other
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.nodes.convert import matrix_from_pose, pose_from_matrix
from hoap3_walk.nodes.params import declare, refuse_non_finite
from hoap3_walk.nodes.spinning import spin
from hoap3_walk.resources import urdf_path

FRAME = "map"
SOLE_FRAMES = {"l": "l_sole", "r": "r_sole"}
FALLEN_TILT = math.cos(math.radians(45.0))  # base_link's z axis this low: the robot is on the floor


def yaw_of(pose) -> float | None:
    """The heading (rad) of a geometry_msgs/Pose's orientation, None for a zero quaternion (no heading)."""
    q = pose.orientation
    if math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) < 1e-9:
        return None
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def plan_problem(msg: Path) -> str | None:
    """Why a `plan` message cannot be followed (frame, NaN), or None. An empty plan is fine: it stops."""
    if msg.header.frame_id != FRAME:
        return f"plan refused: frame '{msg.header.frame_id}', expected '{FRAME}'"
    for i, stamped in enumerate(msg.poses):
        if stamped.header.frame_id not in ("", FRAME):
            return f"plan refused: pose {i} is in frame '{stamped.header.frame_id}', expected '{FRAME}'"
        p, q = stamped.pose.position, stamped.pose.orientation
        if not all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)):
            return f"plan refused: pose {i} has NaN or infinite values"
    if len(msg.poses) == 1:
        return "plan refused: one pose is not a path (it needs a start and a goal)"
    return None


def footstep_of(text: str) -> Footstep | None:
    """A footstep of gait/state's "side x y yaw" text, None if it does not parse."""
    parts = text.split()
    if len(parts) != 4 or parts[0] not in ("l", "r"):
        return None
    try:
        x, y, yaw = (float(v) for v in parts[1:])
    except ValueError:
        return None
    return Footstep(parts[0], Pose2D(x, y, yaw)) if all(math.isfinite(v) for v in (x, y, yaw)) else None


class PathFollowerNode(Node):
    """Walks `plan` with gait_generator's footsteps; see the module docstring for the topics."""

    def __init__(self) -> None:
        super().__init__("path_follower")
        declare(self, "goal_tolerance", 0.02, "the goal is reached when base_footprint is this close to it (m)",
                0.005, 0.2)
        declare(self, "goal_heading_tolerance", math.radians(5.0), "...and its heading this close to the goal "
                "heading (rad)", 0.005, 0.5)
        declare(self, "max_step_length", 0.05, "longest forward step relative to the support foot (m); the "
                "generator reaches 0.05", 0.005, 0.05)
        declare(self, "max_turn", math.radians(15.0), "largest turn of one step (rad, the opening foot); the "
                "generator reaches 15 degrees", 0.02, math.radians(15.0))
        declare(self, "lookahead_steps", 2, "footsteps sent ahead of the one being taken; each is planned again "
                "from tracking when a step lands", 1, 6)
        declare(self, "stuck_steps", 8, "steps without getting closer to the goal before the walk is given up",
                2, 100)
        declare(self, "max_offset", 0.3, "a robot farther than this from a new plan is not on it (m)", 0.01, 2.0)
        declare(self, "fall_height", 0.12, "base_link below this height (m) means the robot fell", 0.0, 0.2)
        declare(self, "standing_timeout", 0.3, "seconds of sim time standing with nothing landing before the "
                "footsteps in flight count as dropped", 0.05, 5.0)
        status_rate = declare(self, "status_rate", 5.0, "path_follower/status publish rate (Hz, sim time)",
                              0.5, 50.0, read_only=True)
        self.add_on_set_parameters_callback(refuse_non_finite)
        self.add_on_set_parameters_callback(self.on_parameters)

        self.model = RobotModel.from_urdf(urdf_path())
        self.follower = PathFollower(self.follow_config(), self.get_parameter("lookahead_steps").value,
                                     self.get_parameter("stuck_steps").value)
        self.base: np.ndarray | None = None
        self.joints: dict[str, float] | None = None
        self.phase = ""
        self.last_landed: str | None = None
        self.planned: Footstep | None = None
        self.busy_time = 0.0  # sim time of the last sign of life of the walk (a send, a landing, not standing)
        self.refused: str | None = None
        self.path_length = math.nan

        self.create_subscription(Path, "plan", self.on_plan, 10)
        self.create_subscription(PoseStamped, "tracking/robot_pose", self.on_robot_pose, 10)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 10)
        self.create_subscription(DiagnosticArray, "gait/state", self.on_gait_state, 200)
        self.footsteps_pub = self.create_publisher(Path, "footsteps", 10)
        self.status_pub = self.create_publisher(DiagnosticArray, "path_follower/status", 10)
        self.create_timer(1.0 / status_rate, self.on_timer)

    # --- parameters ---------------------------------------------------------------------------------

    def follow_config(self, overrides: dict | None = None) -> FollowConfig:
        """The follower's settings from the node's parameters (with pending overrides)."""
        values = {name: self.get_parameter(name).value for name in
                  ("goal_tolerance", "goal_heading_tolerance", "max_step_length", "max_turn", "max_offset")}
        values.update(overrides or {})
        limits = StepLimits(forward=values["max_step_length"], turn=values["max_turn"],
                            turn_knee=min(StepLimits.turn_knee, values["max_turn"]),
                            turning_forward=min(StepLimits.turning_forward, values["max_step_length"]))
        return FollowConfig(limits=limits, goal_tolerance=values["goal_tolerance"],
                            goal_heading_tolerance=values["goal_heading_tolerance"], max_offset=values["max_offset"])

    def on_parameters(self, parameters) -> SetParametersResult:
        """New tolerances and limits apply from the next re-planning on."""
        overrides = {p.name: p.value for p in parameters}
        try:
            config = self.follow_config(overrides)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self.follower.config = config
        self.follower.lookahead = int(overrides.get("lookahead_steps", self.follower.lookahead))
        self.follower.stuck_steps = int(overrides.get("stuck_steps", self.follower.stuck_steps))
        return SetParametersResult(successful=True)

    # --- inputs -------------------------------------------------------------------------------------

    def now(self) -> float:
        """Simulated time (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def refuse(self, reason: str) -> None:
        """Log a refused input; it is reported on the status too."""
        self.get_logger().warn(reason, throttle_duration_sec=1.0)
        self.refused = reason

    def measured_feet(self) -> dict[str, Pose2D] | None:
        """Both soles in `map`: forward kinematics of the measured joints from the tracked base."""
        if self.base is None or self.joints is None:
            return None
        poses = self.model.link_poses(self.joints, self.base)
        return {side: Pose2D.from_matrix(poses[frame]) for side, frame in SOLE_FRAMES.items()}

    def on_plan(self, msg: Path) -> None:
        """Follow a new plan (replacing the one being walked); an empty plan stops the walk."""
        problem = plan_problem(msg)
        if problem is None and msg.poses and self.measured_feet() is None:
            problem = "plan refused: no tracking/robot_pose and joint_states yet, the robot is not located"
        if problem is not None:
            self.refuse(problem)
            self.publish_status()  # each refusal is reported, not only the last before the next status
            return
        feet = self.measured_feet() or {}
        points = [(s.pose.position.x, s.pose.position.y) for s in msg.poses]
        heading = yaw_of(msg.poses[-1].pose) if msg.poses else None
        command = self.follower.set_path(points, heading, feet, self.next_swing())
        if command.refused:
            self.refuse(command.refused)
            self.publish_status()
            return
        self.path_length = self.follower.track.length if self.follower.track is not None and points else math.nan
        self.get_logger().info(f"plan of {len(points)} points: {self.follower.reason}")
        self.execute(command)
        self.publish_status()

    def next_swing(self) -> str | None:
        """The foot gait_generator moves next if it is walking (None when it stands or starts)."""
        if self.phase == "swing" and self.planned is not None:
            return other(self.planned.side)
        if self.phase == "transfer" and self.last_landed is not None:
            return other(self.last_landed)
        return None

    def on_robot_pose(self, msg: PoseStamped) -> None:
        """The tracked base_link pose; a fall ends the walk."""
        if msg.header.frame_id != FRAME:
            self.refuse(f"tracking/robot_pose refused: frame '{msg.header.frame_id}', expected '{FRAME}'")
            return
        p, q = msg.pose.position, msg.pose.orientation
        if not all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)) or \
                math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) < 1e-9:
            self.refuse("tracking/robot_pose refused: NaN, infinite or a zero quaternion")
            return
        self.base = matrix_from_pose(msg.pose)
        fallen = self.base[2, 3] < self.get_parameter("fall_height").value or self.base[2, 2] < FALLEN_TILT
        if fallen and self.follower.state is FollowState.WALKING:
            self.get_logger().error("the robot fell: the walk is over")
            self.execute(self.follower.on_fallen())
            self.publish_status()

    def on_joint_states(self, msg: JointState) -> None:
        """The measured joint angles (rad)."""
        if len(msg.name) != len(msg.position) or not all(math.isfinite(v) for v in msg.position):
            self.refuse("joint_states refused: names and positions differ in length, or NaN")
            return
        self.joints = dict(zip(msg.name, msg.position, strict=True))

    def on_gait_state(self, msg: DiagnosticArray) -> None:
        """gait_generator's phase and landings: re-plan after each landing."""
        if not msg.status:
            return
        values = {kv.key: kv.value for kv in msg.status[0].values}
        phase = values.get("phase", "")
        self.phase = phase
        if phase == "fallen":
            # gait_generator starts again from the measured robot once it is stood up: forget its old frame
            self.follower.generator_restarted()
            if self.follower.state is FollowState.WALKING:
                self.get_logger().error(f"gait_generator says the robot fell ({values.get('reason', '')})")
                self.execute(self.follower.on_fallen())
                self.publish_status()
            return
        self.planned = footstep_of(values.get("planned", "")) if phase == "swing" else None
        now = self.now()
        if phase != "standing":
            self.busy_time = now
        landed = footstep_of(values["landed"]) if "landed" in values else None
        if landed is not None:
            self.last_landed = landed.side
            self.busy_time = now
            feet = self.measured_feet()
            if feet is not None:
                self.execute(self.follower.on_landed(landed, feet[other(landed.side)]))
                self.publish_status()

    # --- outputs ------------------------------------------------------------------------------------

    def execute(self, command: Command) -> None:
        """Send what the follower asks: a stop (empty footsteps) or new footsteps."""
        if command.stop:
            self.publish_footsteps([])
        if command.steps:
            self.publish_footsteps(command.steps)
            self.busy_time = self.now()

    def publish_footsteps(self, steps: list[Footstep]) -> None:
        """footsteps: sole poses with their frame names; empty to stop."""
        stamp = self.get_clock().now().to_msg()
        msg = Path()
        msg.header.stamp, msg.header.frame_id = stamp, FRAME
        for step in steps:
            stamped = PoseStamped()
            stamped.header.stamp, stamped.header.frame_id = stamp, SOLE_FRAMES[step.side]
            stamped.pose = pose_from_matrix(step.pose.matrix())
            msg.poses.append(stamped)
        self.footsteps_pub.publish(msg)

    def on_timer(self) -> None:
        """Notice a generator standing with the walk unfinished, and publish the status."""
        standing = self.phase == "standing"
        idle_for = self.now() - self.busy_time
        if standing and self.follower.state is FollowState.WALKING and \
                idle_for >= self.get_parameter("standing_timeout").value:
            feet = self.measured_feet()
            if feet is not None:
                self.execute(self.follower.on_standing(feet))
        self.publish_status()

    def publish_status(self) -> None:
        """path_follower/status: state, reason and progress of the walk."""
        status = self.follower.status(self.measured_feet())
        values = {"state": status.state.value, "reason": status.reason, "progress": f"{status.progress:.4f}",
                  "remaining": f"{status.remaining:.4f}", "cross_track": f"{status.cross_track:.4f}",
                  "heading_error": f"{status.heading_error:.4f}", "goal_distance": f"{status.goal_distance:.4f}",
                  "steps_landed": str(status.steps_landed), "steps_planned": str(status.steps_planned),
                  "path_length": f"{self.path_length:.4f}", "in_flight": str(len(self.follower.in_flight))}
        if self.refused:
            values["refused"] = self.refused
            self.refused = None
        level = {FollowState.FAILED: DiagnosticStatus.ERROR}.get(status.state, DiagnosticStatus.OK)
        msg = DiagnosticArray(status=[DiagnosticStatus(
            level=level, name="path_follower", hardware_id="hoap3", message=f"{status.state.value}: {status.reason}",
            values=[KeyValue(key=k, value=v) for k, v in values.items()])])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Run path_follower until Ctrl-C."""
    rclpy.init(args=args)
    node = None
    try:
        node = PathFollowerNode()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
