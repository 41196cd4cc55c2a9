"""robot_sim: the simulated HOAP-3, its motor boards and sensors, and the world's ground truth (§VI).

Owns time: steps pybullet in a thread of its own, one physics step per motor-board tick, paced by
`realtime_factor` against the wall clock, and publishes `/clock`. Joint commands arrive in batches of
per-tick postures (trajectory_msgs/JointTrajectory, one point per tick); each physics step applies
the next one, and the last posture is held when commands stop. A batch's `header.stamp` is the planned
time of its first tick (0: right after what is queued); ticks planned for a time already passed are
dropped (`ticks_late` in the status), so every tick is applied at the time it was made for.

Sensors: `joint_states`, `imu/data_raw` (sensor_msgs/Imu), `foot_pressure` (hoap3_walk_msgs/
FootPressure: the 8 FSR forces, N, stamped with the sample's simulated time), `l_foot/wrench` and
`r_foot/wrench` (geometry_msgs/WrenchStamped in the sole frames). Ground truth, for the tracker (the
tracking system, which makes `tracking/*` of it) and the benchmarks only: `ground_truth/robot_pose`
(geometry_msgs/PoseStamped, base_link in `map`, exact) and, once at start (transient local),
`ground_truth/obstacles` (hoap3_walk_msgs/ObstacleArray in `map`: each obstacle's footprint polygon and
height).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from hoap3_walk.interfaces import convert
from hoap3_walk.nodes.convert import imu_msg, joint_state_msg, pose_stamped, stamp, wrench_msg
from hoap3_walk.nodes.diagnostics import TOPIC as DIAGNOSTICS
from hoap3_walk.nodes.diagnostics import log_lines, status_message
from hoap3_walk.nodes.params import declare_all, refuse_non_finite, refuse_with
from hoap3_walk.nodes.qos import LATCHED
from hoap3_walk.nodes.run import run
from hoap3_walk.sim.lockstep import sim_health
from hoap3_walk.sim.node_parameters import (
    ROBOT_SIM_PARAMETERS,
    command_buffer,
    publish_schedule,
    sensor_problem,
    sim_config,
)
from hoap3_walk.sim.physics_loop import PhysicsLoop
from hoap3_walk.sim.robot import HoapSim
from hoap3_walk.sim.world_setup import populate, world_start
from hoap3_walk_msgs.msg import FootPressure, ObstacleArray

SENSOR_DEPTH = 100  # a reliable writer keeps this many samples for a reader that falls behind for a moment


class RobotSim(Node):
    """Publishes the simulated HOAP-3's sensors and ground truth, and applies its joint commands."""

    def __init__(self) -> None:
        super().__init__("robot_sim")
        values = declare_all(self, ROBOT_SIM_PARAMETERS)
        self.add_on_set_parameters_callback(refuse_non_finite)
        # refuse what the physics thread would fail on (an IMU bias not of 3 values)
        self.add_on_set_parameters_callback(refuse_with(sensor_problem))
        self.physics_dt = values["physics_dt"]
        config = sim_config(values)  # raises on a bad bias, with the reason
        self.sim = HoapSim(config, urdf=values["urdf_file"] or None)
        self.world = populate(self.sim, values["world_file"])
        self.start = world_start(self.world)
        self.sim.reset(*self.start)
        self.urdf_text = Path(self.sim.urdf_path).read_text()

        self.schedule = publish_schedule(values)
        commands = command_buffer(values, self.sim.lower, self.sim.upper)
        self.loop = PhysicsLoop(
            self.sim, commands, self.publish_due, lambda: self.get_parameter("realtime_factor").value
        )
        self.add_post_set_parameters_callback(self.on_parameters_set)

        self.clock_pub = self.create_publisher(Clock, "/clock", SENSOR_DEPTH)  # 200 Hz: 10 was 50 ms of stall
        self.joint_pub = self.create_publisher(JointState, "joint_states", SENSOR_DEPTH)
        self.imu_pub = self.create_publisher(Imu, "imu/data_raw", SENSOR_DEPTH)
        self.pressure_pub = self.create_publisher(FootPressure, "foot_pressure", SENSOR_DEPTH)
        self.wrench_pubs = {
            s: self.create_publisher(WrenchStamped, f"{s}_foot/wrench", SENSOR_DEPTH) for s in ("l", "r")
        }
        # the exact pose and obstacles: the tracker measures them for everyone else (tracking/*)
        self.pose_pub = self.create_publisher(PoseStamped, "ground_truth/robot_pose", SENSOR_DEPTH)
        self.obstacles_pub = self.create_publisher(ObstacleArray, "ground_truth/obstacles", LATCHED)
        self.description_pub = self.create_publisher(String, "robot_description", LATCHED)
        self.status_pub = self.create_publisher(DiagnosticArray, "robot_sim/status", 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        # one message per `reset` (stamp: the simulated time of it), so controllers restart from the new posture
        self.resets_pub = self.create_publisher(Header, "robot_sim/resets", 10)
        self.create_subscription(JointTrajectory, "joint_commands", self.on_commands, 20)
        self.create_service(Trigger, "reset", self.on_reset)

        self.description_pub.publish(String(data=self.urdf_text))
        self.obstacles_pub.publish(
            convert.obstacle_array([] if self.world is None else self.world.obstacles, "map", self.sim.time)
        )
        self.loop.start(alive=self.context.ok)  # the physics thread, until the node is destroyed or shut down
        self.get_logger().info(
            f"HOAP-3 standing at {self.start}, {len(self.sim.obstacles)} obstacles, "
            f"physics {self.physics_dt * 1e3:g} ms, realtime factor {values['realtime_factor']:g}"
        )

    def now_stamp(self):
        """The simulated time as a message stamp."""
        return stamp(self.sim.time)

    # --- inputs ---------------------------------------------------------------------------------------

    def on_parameters_set(self, parameters: list[Parameter]) -> None:
        """Apply new sensor noise, biases or seed (checked before they were set)."""
        self.loop.set_sensor_parameters({p.name: p.value for p in parameters})

    def on_commands(self, msg: JointTrajectory) -> None:
        """Queue a batch of per-tick postures; a bad batch is refused whole, with the reason logged."""
        try:
            postures, planned = convert.joint_commands_of(msg)
        except ValueError as error:
            self.get_logger().warn(f"joint_commands refused: {error}", throttle_duration_sec=2.0)
            return
        log_lines(self, self.loop.add_commands(postures, planned))

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Stand the robot at its start pose again and forget queued commands."""
        self.loop.reset(self.start, lambda t: self.resets_pub.publish(Header(stamp=stamp(t), frame_id="map")))
        response.success = True
        response.message = f"robot standing at {self.start}"
        self.get_logger().info(response.message)
        return response

    # --- the physics thread ---------------------------------------------------------------------------

    def publish_due(self) -> None:
        """Publish every stream whose period divides the current tick."""
        now = self.now_stamp()
        for stream in self.schedule.due(self.sim.ticks):
            if stream == "clock":
                self.clock_pub.publish(Clock(clock=now))
            elif stream == "joint_states":
                self.joint_pub.publish(
                    joint_state_msg(self.sim.joint_positions(), *self.sim.joint_velocities_efforts(), now)
                )
            elif stream == "imu":
                noise = self.sim.config.imu_noise
                self.imu_pub.publish(imu_msg(*self.sim.imu(), noise.accel_std, noise.gyro_std, now))
            elif stream == "foot_pressure":
                self.publish_feet(now)
            elif stream == "status":
                self.publish_status(now)
            elif stream == "ground_truth":
                self.pose_pub.publish(pose_stamped(self.sim.base_pose(), "map", now))

    def publish_status(self, now) -> None:
        """Once a simulated second: ticks applied from commands, held (no command queued), dropped; fallen."""
        health = sim_health(self.sim.time, self.sim.ticks, self.loop.commands, self.sim.has_fallen(), self.loop.pacer)
        msg = DiagnosticArray(status=[status_message(self.get_name(), health)])
        msg.header.stamp = now
        self.status_pub.publish(msg)
        self.diagnostics_pub.publish(msg)

    def publish_feet(self, now) -> None:
        """The eight FSR forces (N; per foot: front outer, front inner, back outer, back inner) and the wrenches."""
        feet = self.sim.feet()
        forces = np.concatenate([feet["l"].fsr, feet["r"].fsr])
        self.pressure_pub.publish(convert.foot_pressure_msg(forces, self.sim.time))
        for side, pub in self.wrench_pubs.items():
            pub.publish(wrench_msg(feet[side].force, feet[side].torque, f"{side}_sole", now))

    def destroy_node(self) -> None:
        """Stop the physics thread before the publishers go away."""
        self.loop.join(timeout=2.0)
        self.sim.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run robot_sim until Ctrl-C or SIGTERM; a bad URDF or world file ends it at once with the reason."""
    return run(RobotSim, args, name="robot_sim")


if __name__ == "__main__":
    sys.exit(main())
