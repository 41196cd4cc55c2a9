"""robot_sim: the simulated HOAP-3, its motor boards and sensors, and the tracking system (§VI).

Owns time: steps pybullet in a thread of its own, one physics step per motor-board tick, paced by
`realtime_factor` against the wall clock, and publishes `/clock`. Joint commands arrive in batches of
per-tick postures (trajectory_msgs/JointTrajectory, one point per tick); each physics step applies
the next one, and the last posture is held when commands stop.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS
from hoap3_walk.nodes.convert import obstacle_markers, pose_from_matrix, stamp, vector3
from hoap3_walk.nodes.params import declare, refuse_non_finite
from hoap3_walk.nodes.spinning import spin
from hoap3_walk.sim.pacing import WallPacer
from hoap3_walk.sim.robot import FSR_LINKS, HoapSim, ImuNoise, SimConfig
from hoap3_walk.sim.world_setup import populate, world_start

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
SENSOR_DEPTH = 100  # a reliable writer keeps this many samples for a reader that falls behind for a moment
MAX_BUFFERED_TICKS = 2000  # 2 s of commands at 1 ms; older ticks are dropped (and counted) beyond that
RESET_GRACE = 2.0  # s (wall) after a reset in which batches made for the robot before it are dropped ...
RESET_MATCH = 0.05  # rad: ... recognised by starting this far from the posture the robot was reset to


class RobotSim(Node):
    """Publishes the simulated HOAP-3's sensors and ground truth, and applies its joint commands."""

    def __init__(self) -> None:
        super().__init__("robot_sim")
        self.physics_dt = declare(self, "physics_dt", 0.001, "physics step (s); the motor boards' frame is 1 ms",
                                  1e-4, 1e-2, read_only=True)
        self.realtime_factor = declare(self, "realtime_factor", 1.0,
                                       "simulated seconds per wall second; 0 runs as fast as the machine goes", 0.0,
                                       100.0)
        gui = declare(self, "gui", False, "open the pybullet GUI (needs a display)", read_only=True)
        self.wait_for_commands = declare(self, "wait_for_commands", True, "lockstep: once joint_commands arrive, "
                                         "simulated time waits for the next ones instead of running ahead",
                                         read_only=True)
        self.command_wait = declare(self, "command_wait", 3.0, "longest wall time (s) the lockstep waits before "
                                    "holding the last posture", 0.0, 10.0, read_only=True)
        world_file = declare(self, "world_file", "", "obstacles and start pose (YAML); empty: the package's "
                             "config/world.yaml; 'none': an empty floor", read_only=True)
        urdf_file = declare(self, "urdf_file", "", "robot URDF; empty: the package's urdf/hoap3.urdf", read_only=True)
        rates = {}
        # Defaults sized for a 2-core machine running the whole graph in Python (about 600 messages/s).
        for name, default in (("joint_states", 100), ("imu", 100), ("foot_pressure", 100), ("tracking", 100),
                              ("clock", 200)):
            rates[name] = declare(self, f"rates.{name}", float(default), f"{name} publish rate (Hz, simulated time)",
                                  1.0, 1000.0, read_only=True)
        noise = ImuNoise(
            accel_std=declare(self, "imu.accel_noise_std", 0.05, "accelerometer white noise (m/s^2)", 0.0, 10.0),
            gyro_std=declare(self, "imu.gyro_noise_std", 0.005, "gyro white noise (rad/s)", 0.0, 1.0),
            accel_bias=tuple(declare(self, "imu.accel_bias", [0.0, 0.0, 0.0], "accelerometer bias (m/s^2)")),
            gyro_bias=tuple(declare(self, "imu.gyro_bias", [0.0, 0.0, 0.0], "gyro bias (rad/s)")),
        )
        fsr_noise = declare(self, "fsr_noise_std", 0.05, "FSR white noise per sensor (N)", 0.0, 10.0)
        seed = declare(self, "seed", 0, "random seed of the sensor noise", 0, 2**31 - 1)
        self.add_on_set_parameters_callback(refuse_non_finite)
        for name in ("imu.accel_bias", "imu.gyro_bias"):
            values = self.get_parameter(name).value
            if len(values) != 3:
                raise ValueError(f"parameter {name} needs 3 values, got {len(values)}")

        config = SimConfig(physics_dt=self.physics_dt, gui=gui, imu_noise=noise, fsr_noise_std=fsr_noise, seed=seed)
        self.sim = HoapSim(config, urdf=urdf_file or None)
        self.world = populate(self.sim, world_file)
        self.start = world_start(self.world)
        self.sim.reset(*self.start)
        self.urdf_text = Path(self.sim.urdf_path).read_text()

        self.periods = {name: max(1, round(1.0 / (rate * self.physics_dt))) for name, rate in rates.items()}
        self.lock = threading.Lock()
        self.arrived = threading.Condition()
        self.last_arrival = -math.inf  # wall time of the last joint_commands batch
        self.reset_wall = -math.inf  # wall time of the last reset (see RESET_GRACE)
        self.commands: deque[np.ndarray] = deque()
        self.ticks_applied = 0
        self.ticks_dropped = 0

        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.joint_pub = self.create_publisher(JointState, "joint_states", SENSOR_DEPTH)
        self.imu_pub = self.create_publisher(Imu, "imu/data_raw", SENSOR_DEPTH)
        self.pressure_pub = self.create_publisher(Float64MultiArray, "foot_pressure", SENSOR_DEPTH)
        self.wrench_pubs = {
            s: self.create_publisher(WrenchStamped, f"{s}_foot/wrench", SENSOR_DEPTH) for s in ("l", "r")}
        self.pose_pub = self.create_publisher(PoseStamped, "tracking/robot_pose", SENSOR_DEPTH)
        self.obstacles_pub = self.create_publisher(MarkerArray, "tracking/obstacles", LATCHED)
        self.description_pub = self.create_publisher(String, "robot_description", LATCHED)
        self.status_pub = self.create_publisher(DiagnosticArray, "robot_sim/status", 10)
        # one message per `reset` (stamp: the simulated time of it), so controllers restart from the new posture
        self.resets_pub = self.create_publisher(Header, "robot_sim/resets", 10)
        self.create_subscription(JointTrajectory, "joint_commands", self.on_commands, 20)
        self.create_service(Trigger, "reset", self.on_reset)

        self.description_pub.publish(String(data=self.urdf_text))
        self.obstacles_pub.publish(obstacle_markers(self.world, self.now_stamp()))
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self.run, name="physics", daemon=True)
        self.thread.start()
        self.get_logger().info(
            f"HOAP-3 standing at {self.start}, {len(self.sim.obstacles)} obstacles, "
            f"physics {self.physics_dt * 1e3:g} ms, realtime factor {self.realtime_factor:g}")

    def now_stamp(self):
        """The simulated time as a message stamp."""
        return stamp(self.sim.time)

    # --- inputs ---------------------------------------------------------------------------------------

    def on_commands(self, msg: JointTrajectory) -> None:
        """Queue a batch of per-tick postures; a bad batch is refused whole, with the reason logged."""
        names = list(msg.joint_names)
        if sorted(names) != sorted(JOINT_NAMES):
            self.get_logger().warn(f"joint_commands refused: need the {NUM_JOINTS} joints {list(JOINT_NAMES)}, "
                                   f"got {names}", throttle_duration_sec=2.0)
            return
        order = [names.index(n) for n in JOINT_NAMES]
        postures = []
        for k, point in enumerate(msg.points):
            values = np.asarray(point.positions, dtype=float)
            if values.shape != (NUM_JOINTS,):
                self.get_logger().warn(f"joint_commands refused: point {k} has {values.size} positions, "
                                       f"not {NUM_JOINTS}", throttle_duration_sec=2.0)
                return
            if not np.all(np.isfinite(values)):
                self.get_logger().warn(f"joint_commands refused: point {k} has NaN or infinite positions",
                                       throttle_duration_sec=2.0)
                return
            postures.append(values[order])
        if time.monotonic() - self.reset_wall < RESET_GRACE and postures:
            # commands already on their way at a reset were made for the fallen robot: a controller that
            # restarted from the new posture (the interpolator does, on robot_sim/resets) starts near it
            with self.lock:
                gap = float(np.max(np.abs(postures[0] - self.sim.joint_positions())))
            if gap > RESET_MATCH:
                self.get_logger().info(f"joint_commands dropped: made before the reset (they start {gap:.2f} rad "
                                       "from the robot's posture)", throttle_duration_sec=0.5)
                return
            self.reset_wall = -math.inf
        clamped = [np.clip(q, self.sim.lower, self.sim.upper) for q in postures]
        if any(not np.array_equal(a, b) for a, b in zip(postures, clamped, strict=True)):
            self.get_logger().warn("joint_commands beyond the joint limits were clamped to them",
                                   throttle_duration_sec=2.0)
        with self.lock:
            self.commands.extend(clamped)
            self.last_arrival = time.monotonic()
            while len(self.commands) > MAX_BUFFERED_TICKS:
                self.commands.popleft()
                self.ticks_dropped += 1
        with self.arrived:
            self.arrived.notify_all()

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Stand the robot at its start pose again and forget queued commands."""
        with self.lock:
            self.commands.clear()
            self.last_arrival = -math.inf
            self.sim.reset(*self.start)
            self.reset_wall = time.monotonic()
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
            silence = time.monotonic() - self.last_arrival
            if self.wait_for_commands and len(self.commands) < batch and silence < self.command_wait:
                # Lockstep: while a controller drives the robot, the world waits for its next ticks rather
                # than holding the posture because a process lagged; after `command_wait` (wall) of
                # silence the controller has stopped, and the world runs on holding the last posture.
                # The pacer makes up a short wait afterwards, so the pace stays realtime on average.
                with self.arrived:
                    self.arrived.wait_for(lambda: len(self.commands) >= batch or self.stopping.is_set(),
                                          timeout=self.command_wait - silence)
            with self.lock:
                for _ in range(batch):
                    if self.commands:
                        self.sim.set_command(self.commands.popleft())
                        self.ticks_applied += 1
                    self.sim.step()
                    self.publish_due()
            pause = pacer.sleep_for(self.sim.time, time.monotonic(), self.get_parameter("realtime_factor").value)
            if pause > 0:
                self.stopping.wait(pause)

    def publish_due(self) -> None:
        """Publish every stream whose period divides the current tick."""
        tick = self.sim.ticks
        now = self.now_stamp()
        if tick % self.periods["clock"] == 0:
            self.clock_pub.publish(Clock(clock=now))
        if tick % self.periods["joint_states"] == 0:
            self.publish_joint_states(now)
        if tick % self.periods["imu"] == 0:
            self.publish_imu(now)
        if tick % self.periods["foot_pressure"] == 0:
            self.publish_feet(now)
        if tick % round(1.0 / self.physics_dt) == 0:
            self.publish_status(now)
        if tick % self.periods["tracking"] == 0:
            msg = PoseStamped()
            msg.header.stamp, msg.header.frame_id = now, "map"
            msg.pose = pose_from_matrix(self.sim.base_pose())
            self.pose_pub.publish(msg)

    def publish_status(self, now) -> None:
        """Once a simulated second: ticks applied from commands, held (no command queued), dropped."""
        held = self.sim.ticks - self.ticks_applied
        values = {"sim_time": f"{self.sim.time:.3f}", "ticks": str(self.sim.ticks),
                  "ticks_applied": str(self.ticks_applied), "ticks_held": str(held),
                  "ticks_dropped": str(self.ticks_dropped), "commands_queued": str(len(self.commands)),
                  "fallen": str(self.sim.has_fallen())}
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name="robot_sim", hardware_id="hoap3_sim",
                                  message="running", values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = now
        self.status_pub.publish(msg)

    def publish_joint_states(self, now) -> None:
        """Encoder positions, velocities and motor torques."""
        velocities, efforts = self.sim.joint_velocities_efforts()
        msg = JointState(name=list(JOINT_NAMES), position=self.sim.joint_positions().tolist(),
                         velocity=velocities.tolist(), effort=efforts.tolist())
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
        """The eight FSR forces and the per-foot wrenches in the sole frames.

        Forces (N) are in the order l then r: front outer, front inner, back outer, back inner.
        """
        feet = self.sim.feet()
        forces = np.concatenate([feet["l"].fsr, feet["r"].fsr])
        msg = Float64MultiArray(data=forces.tolist())
        msg.layout.dim = [MultiArrayDimension(label=",".join(FSR_LINKS), size=len(FSR_LINKS), stride=len(FSR_LINKS))]
        self.pressure_pub.publish(msg)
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


def main(args: list[str] | None = None) -> None:
    """Run robot_sim until Ctrl-C; a bad URDF or world file ends it at once with the reason."""
    rclpy.init(args=args)
    node = None
    try:
        node = RobotSim()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (OSError, ValueError) as error:  # UrdfError and the world loader's errors are ValueErrors
        rclpy.logging.get_logger("robot_sim").fatal(str(error))
        sys.exit(1)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
