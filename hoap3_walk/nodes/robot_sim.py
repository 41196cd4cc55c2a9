"""robot_sim: the simulated HOAP-3, its motor boards and sensors, and the tracking system (§VI).

Owns time: steps pybullet in a thread of its own, one physics step per motor-board tick, paced by
`realtime_factor` against the wall clock, and publishes `/clock`. Joint commands arrive in batches of
per-tick postures (trajectory_msgs/JointTrajectory, one point per tick); each physics step applies
the next one, and the last posture is held when commands stop. A batch's `header.stamp` is the planned
time of its first tick (0: right after what is queued); ticks planned for a time already passed are
dropped (`ticks_late` in the status), so every tick is applied at the time it was made for.

Sensors: `joint_states`, `imu/data_raw` (sensor_msgs/Imu), `foot_pressure` (hoap3_walk_msgs/
FootPressure: the 8 FSR forces, N, stamped with the sample's simulated time), `l_foot/wrench` and
`r_foot/wrench` (geometry_msgs/WrenchStamped in the sole frames). Tracking: `tracking/robot_pose`
(geometry_msgs/PoseStamped, base_link in `map`) and, once at start (transient local),
`tracking/obstacles` (hoap3_walk_msgs/ObstacleArray in `map`: each obstacle's footprint polygon and
height, what the planner plans around) with `tracking/obstacles/markers` (visualization_msgs/
MarkerArray: the same obstacles as outlines, for RViz and Foxglove).
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hoap3_walk.interfaces import convert
from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS
from hoap3_walk.nodes.convert import obstacle_markers, pose_from_matrix, stamp, vector3
from hoap3_walk.nodes.diagnostics import TOPIC as DIAGNOSTICS
from hoap3_walk.nodes.diagnostics import status_message
from hoap3_walk.nodes.params import declare, refuse_non_finite
from hoap3_walk.nodes.qos import LATCHED
from hoap3_walk.nodes.run import run
from hoap3_walk.sim.lockstep import CommandBuffer, PublishSchedule, sim_health
from hoap3_walk.sim.pacing import WallPacer
from hoap3_walk.sim.robot import HoapSim, ImuNoise, SimConfig
from hoap3_walk.sim.world_setup import populate, world_start
from hoap3_walk.throttle import LogThrottle
from hoap3_walk_msgs.msg import FootPressure, ObstacleArray

SENSOR_DEPTH = 100  # a reliable writer keeps this many samples for a reader that falls behind for a moment
PACE_CHECK = 0.1  # s: the longest pause between looks at realtime_factor (a new factor applies within this)
BIAS_PARAMETERS = ("imu.accel_bias", "imu.gyro_bias")


def bias_problem(name: str, values: list[float]) -> str | None:
    """Why `values` cannot be IMU bias `name` (it needs x, y, z), or None."""
    return None if len(values) == 3 else f"parameter {name} needs 3 values, got {len(values)}"


def refuse_bad_bias(parameters: list[Parameter]) -> SetParametersResult:
    """A parameter callback refusing an IMU bias that is not 3 values (the physics thread would fail on it)."""
    for parameter in parameters:
        problem = bias_problem(parameter.name, parameter.value) if parameter.name in BIAS_PARAMETERS else None
        if problem:
            return SetParametersResult(successful=False, reason=problem)
    return SetParametersResult(successful=True)


class RobotSim(Node):
    """Publishes the simulated HOAP-3's sensors and ground truth, and applies its joint commands."""

    def __init__(self) -> None:
        super().__init__("robot_sim")
        self.physics_dt = declare(
            self, "physics_dt", 0.001, "physics step (s); the motor boards' frame is 1 ms", 1e-4, 1e-2, read_only=True
        )
        self.realtime_factor = declare(
            self,
            "realtime_factor",
            1.0,
            "simulated seconds per wall second; 0 runs as fast as the machine goes",
            0.0,
            100.0,
        )
        gui = declare(self, "gui", False, "open the pybullet GUI (needs a display)", read_only=True)
        wait_for_commands = declare(
            self,
            "wait_for_commands",
            True,
            "lockstep: once joint_commands arrive, simulated time waits for the next ones instead of running ahead",
            read_only=True,
        )
        command_wait = declare(
            self,
            "command_wait",
            3.0,
            "longest wall time (s) the lockstep waits before holding the last posture",
            0.0,
            10.0,
            read_only=True,
        )
        world_file = declare(
            self,
            "world_file",
            "",
            "obstacles and start pose (YAML); empty: the package's config/world.yaml; 'none': an empty floor",
            read_only=True,
        )
        urdf_file = declare(self, "urdf_file", "", "robot URDF; empty: the package's urdf/hoap3.urdf", read_only=True)
        rates = {}
        # Defaults sized for a 2-core machine running the whole graph in Python (about 600 messages/s).
        for name, default in (
            ("joint_states", 100),
            ("imu", 100),
            ("foot_pressure", 100),
            ("tracking", 100),
            ("clock", 200),
        ):
            rates[name] = declare(
                self,
                f"rates.{name}",
                float(default),
                f"{name} publish rate (Hz, simulated time)",
                1.0,
                1000.0,
                read_only=True,
            )
        noise = ImuNoise(
            accel_std=declare(self, "imu.accel_noise_std", 0.05, "accelerometer white noise (m/s^2)", 0.0, 10.0),
            gyro_std=declare(self, "imu.gyro_noise_std", 0.005, "gyro white noise (rad/s)", 0.0, 1.0),
            accel_bias=tuple(declare(self, "imu.accel_bias", [0.0, 0.0, 0.0], "accelerometer bias (m/s^2)")),
            gyro_bias=tuple(declare(self, "imu.gyro_bias", [0.0, 0.0, 0.0], "gyro bias (rad/s)")),
        )
        fsr_noise = declare(self, "fsr_noise_std", 0.05, "FSR white noise per sensor (N)", 0.0, 10.0)
        seed = declare(self, "seed", 0, "random seed of the sensor noise", 0, 2**31 - 1)
        self.add_on_set_parameters_callback(refuse_non_finite)
        self.add_on_set_parameters_callback(refuse_bad_bias)
        for name in BIAS_PARAMETERS:
            problem = bias_problem(name, self.get_parameter(name).value)
            if problem:
                raise ValueError(problem)

        config = SimConfig(physics_dt=self.physics_dt, gui=gui, imu_noise=noise, fsr_noise_std=fsr_noise, seed=seed)
        self.sim = HoapSim(config, urdf=urdf_file or None)
        self.world = populate(self.sim, world_file)
        self.start = world_start(self.world)
        self.sim.reset(*self.start)
        self.urdf_text = Path(self.sim.urdf_path).read_text()

        order = ("clock", "joint_states", "imu", "foot_pressure", "status", "tracking")  # within a tick
        rates["status"] = 1.0
        self.schedule = PublishSchedule.from_rates({name: rates[name] for name in order}, self.physics_dt)
        self.lock = threading.Lock()
        self.arrived = threading.Condition()
        self.commands = CommandBuffer(
            self.sim.lower,
            self.sim.upper,
            command_wait=command_wait,
            wait_for_commands=wait_for_commands,
            tick=self.physics_dt,
        )
        self.log_throttle = LogThrottle(period=2.0)  # each reason at most every 2 s
        self.add_post_set_parameters_callback(self.on_parameters_set)

        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.joint_pub = self.create_publisher(JointState, "joint_states", SENSOR_DEPTH)
        self.imu_pub = self.create_publisher(Imu, "imu/data_raw", SENSOR_DEPTH)
        self.pressure_pub = self.create_publisher(FootPressure, "foot_pressure", SENSOR_DEPTH)
        self.wrench_pubs = {
            s: self.create_publisher(WrenchStamped, f"{s}_foot/wrench", SENSOR_DEPTH) for s in ("l", "r")
        }
        self.pose_pub = self.create_publisher(PoseStamped, "tracking/robot_pose", SENSOR_DEPTH)
        self.obstacles_pub = self.create_publisher(ObstacleArray, "tracking/obstacles", LATCHED)
        self.obstacle_markers_pub = self.create_publisher(MarkerArray, "tracking/obstacles/markers", LATCHED)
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
        self.obstacle_markers_pub.publish(obstacle_markers(self.world, self.now_stamp()))
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self.run, name="physics", daemon=True)
        self.thread.start()
        self.get_logger().info(
            f"HOAP-3 standing at {self.start}, {len(self.sim.obstacles)} obstacles, "
            f"physics {self.physics_dt * 1e3:g} ms, realtime factor {self.realtime_factor:g}"
        )

    def now_stamp(self):
        """The simulated time as a message stamp."""
        return stamp(self.sim.time)

    # --- inputs ---------------------------------------------------------------------------------------

    def on_parameters_set(self, parameters: list[Parameter]) -> None:
        """Apply new sensor noise, biases or seed (the ranges were checked by the descriptors)."""
        config = self.sim.config
        with self.lock:
            for parameter in parameters:
                name, value = parameter.name, parameter.value
                if name in ("imu.accel_noise_std", "imu.gyro_noise_std"):
                    field = "accel_std" if name == "imu.accel_noise_std" else "gyro_std"
                    config.imu_noise = replace(config.imu_noise, **{field: value})
                elif name in ("imu.accel_bias", "imu.gyro_bias"):
                    config.imu_noise = replace(config.imu_noise, **{name[4:]: tuple(value)})
                elif name == "fsr_noise_std":
                    config.fsr_noise_std = value
                elif name == "seed":  # the noise starts again from this seed
                    config.seed = value
                    self.sim.rng = np.random.default_rng(value)

    def on_commands(self, msg: JointTrajectory) -> None:
        """Queue a batch of per-tick postures; a bad batch is refused whole, with the reason logged."""
        names = list(msg.joint_names)
        if sorted(names) != sorted(JOINT_NAMES):
            self.get_logger().warn(
                f"joint_commands refused: need the {NUM_JOINTS} joints {list(JOINT_NAMES)}, got {names}",
                throttle_duration_sec=2.0,
            )
            return
        order = [names.index(n) for n in JOINT_NAMES]
        postures = [np.asarray(point.positions, dtype=float) for point in msg.points]
        postures = [values[order] if values.shape == (NUM_JOINTS,) else values for values in postures]
        planned = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9  # 0: right after what is buffered
        with self.lock:  # between two step batches: sim.time is when the next buffered tick is applied
            result = self.commands.add(
                postures, time.monotonic(), self.sim.joint_positions(), start=planned or None, now=self.sim.time
            )
        wall = time.monotonic()
        if result.refused and self.log_throttle.admit(result.refused, wall):
            self.get_logger().warn(f"joint_commands refused: {result.refused}")
        elif result.dropped and self.log_throttle.admit("dropped", wall, 0.5):
            self.get_logger().info(f"joint_commands dropped: {result.dropped}")
        elif result.clamped and self.log_throttle.admit("clamped", wall):
            self.get_logger().warn("joint_commands beyond the joint limits were clamped to them")
        if result.accepted:
            with self.arrived:
                self.arrived.notify_all()

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Stand the robot at its start pose again and forget queued commands."""
        with self.lock:
            self.commands.reset(time.monotonic())
            self.sim.reset(*self.start)
            self.resets_pub.publish(Header(stamp=self.now_stamp(), frame_id="map"))
        response.success = True
        response.message = f"robot standing at {self.start}"
        self.get_logger().info(response.message)
        return response

    # --- the physics thread ---------------------------------------------------------------------------

    def run(self) -> None:
        """Step the physics, apply one command per tick, publish the sensors when due, pace to the wall."""
        try:
            self._run()
        except Exception:
            if self.context.ok() and not self.stopping.is_set():
                raise
            # Ctrl-C shut the context down between a check and a publish: a normal end

    def _run(self) -> None:
        batch = max(1, round(0.005 / self.physics_dt))
        pacer = WallPacer()
        while not self.stopping.is_set() and rclpy.ok():
            wait = self.commands.wait_time(batch, time.monotonic())
            if wait > 0:
                # the lockstep (sim.lockstep); the pacer makes up a short wait afterwards, so the pace stays
                # realtime on average
                with self.arrived:
                    self.arrived.wait_for(
                        lambda: len(self.commands.ticks) >= batch or self.stopping.is_set(), timeout=wait
                    )
            with self.lock:
                for _ in range(batch):
                    command = self.commands.next_tick()
                    if command is not None:
                        self.sim.set_command(command)
                    self.sim.step()
                    self.publish_due()
            # in short naps: a new realtime_factor (the pacer starts a new schedule for it) ends a long pause
            pause = pacer.sleep_for(self.sim.time, time.monotonic(), self.get_parameter("realtime_factor").value)
            while pause > 0 and not self.stopping.is_set():
                self.stopping.wait(min(pause, PACE_CHECK))
                pause = pacer.sleep_for(self.sim.time, time.monotonic(), self.get_parameter("realtime_factor").value)

    def publish_due(self) -> None:
        """Publish every stream whose period divides the current tick."""
        now = self.now_stamp()
        for stream in self.schedule.due(self.sim.ticks):
            if stream == "clock":
                self.clock_pub.publish(Clock(clock=now))
            elif stream == "joint_states":
                self.publish_joint_states(now)
            elif stream == "imu":
                self.publish_imu(now)
            elif stream == "foot_pressure":
                self.publish_feet(now)
            elif stream == "status":
                self.publish_status(now)
            elif stream == "tracking":
                msg = PoseStamped()
                msg.header.stamp, msg.header.frame_id = now, "map"
                msg.pose = pose_from_matrix(self.sim.base_pose())
                self.pose_pub.publish(msg)

    def publish_status(self, now) -> None:
        """Once a simulated second: ticks applied from commands, held (no command queued), dropped; fallen."""
        health = sim_health(self.sim.time, self.sim.ticks, self.commands, self.sim.has_fallen())
        msg = DiagnosticArray(status=[status_message(self.get_name(), health)])
        msg.header.stamp = now
        self.status_pub.publish(msg)
        self.diagnostics_pub.publish(msg)

    def publish_joint_states(self, now) -> None:
        """Encoder positions, velocities and motor torques."""
        velocities, efforts = self.sim.joint_velocities_efforts()
        msg = JointState(
            name=list(JOINT_NAMES),
            position=self.sim.joint_positions().tolist(),
            velocity=velocities.tolist(),
            effort=efforts.tolist(),
        )
        msg.header.stamp = now
        self.joint_pub.publish(msg)

    def publish_imu(self, now) -> None:
        """Accelerometer and gyro; there is no orientation estimate (covariance[0] = -1, sensor_msgs/Imu)."""
        accel, gyro = self.sim.imu()
        msg = Imu()
        msg.header.stamp, msg.header.frame_id = now, "imu_link"
        msg.orientation_covariance[0] = -1.0
        msg.linear_acceleration, msg.angular_velocity = vector3(accel), vector3(gyro)
        noise = self.sim.config.imu_noise
        for i in (0, 4, 8):
            msg.linear_acceleration_covariance[i] = noise.accel_std**2
            msg.angular_velocity_covariance[i] = noise.gyro_std**2
        self.imu_pub.publish(msg)

    def publish_feet(self, now) -> None:
        """The eight FSR forces (N; per foot: front outer, front inner, back outer, back inner) and the wrenches."""
        feet = self.sim.feet()
        self.pressure_pub.publish(
            convert.foot_pressure_msg(np.concatenate([feet["l"].fsr, feet["r"].fsr]), self.sim.time)
        )
        for side, pub in self.wrench_pubs.items():
            wrench = WrenchStamped()
            wrench.header.stamp, wrench.header.frame_id = now, f"{side}_sole"
            wrench.wrench.force, wrench.wrench.torque = vector3(feet[side].force), vector3(feet[side].torque)
            pub.publish(wrench)

    def destroy_node(self) -> None:
        """Stop the physics thread before the publishers go away."""
        self.stopping.set()
        with self.arrived:
            self.arrived.notify_all()
        if self.thread.is_alive():
            self.thread.join(timeout=2.0)
        self.sim.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run robot_sim until Ctrl-C or SIGTERM; a bad URDF or world file ends it at once with the reason."""
    return run(RobotSim, args, name="robot_sim")


if __name__ == "__main__":
    sys.exit(main())
