"""The simulated HOAP-3 in pybullet: motors, encoders, IMU, foot pressure sensors, ground truth.

Motors run under position control, and the tracking system of the paper's §VI gives the ground truth.

Time advances only through `step()`, one physics step (default 1 ms, the motor boards' frame) at a
time, so the simulation is deterministic and as fast as the machine allows; pacing against the wall
clock is the node's job. Joint arrays are in device order (`hoap3_walk.model.joints.JOINT_NAMES`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet

from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS, joint_table, quantize
from hoap3_walk.model.urdf import load_urdf
from hoap3_walk.resources import urdf_path as default_urdf_path

GRAVITY = 9.81  # m/s^2
FSR_SITES = ("front_outer", "front_inner", "back_outer", "back_inner")
FSR_LINKS = tuple(f"{side}_fsr_{site}" for side in ("l", "r") for site in FSR_SITES)
SOLE_FRICTION = 0.7  # hoap3_facts.md (MC)


@dataclass
class ImuNoise:
    """Gaussian white noise (standard deviations) and constant biases of the IMU."""

    accel_std: float = 0.05  # m/s^2
    gyro_std: float = 0.005  # rad/s
    accel_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s^2
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s


@dataclass
class SimConfig:
    """Settings of the simulated world."""

    physics_dt: float = 0.001  # s, the HOAP-3 motor boards' control frame
    gui: bool = False
    imu_noise: ImuNoise = field(default_factory=ImuNoise)
    fsr_noise_std: float = 0.05  # N per sensor
    seed: int = 0
    position_gain: float = 0.6  # pybullet position-control gain (Kp of the motor boards' local PD)
    velocity_gain: float = 1.0
    solver_iterations: int = 10  # with the compliant pads, 10 iterations stand as still as 30


def stance_angles(knee: float = math.radians(40.0)) -> np.ndarray:
    """Joint angles (rad, device order) of a symmetric stance with feet flat under the hips.

    The hip and ankle pitch each take half the knee flexion, so the soles stay parallel to the pelvis.
    """
    q = np.zeros(NUM_JOINTS)
    for side in ("l", "r"):
        q[JOINT_NAMES.index(f"{side}_hip_pitch")] = -knee / 2
        q[JOINT_NAMES.index(f"{side}_knee")] = knee
        q[JOINT_NAMES.index(f"{side}_ankle_pitch")] = -knee / 2
    return q


def stance_base_height(knee: float = math.radians(40.0)) -> float:
    """Height (m) of base_link above the floor in `stance_angles(knee)`."""
    return 2 * 0.105 * math.cos(knee / 2) + 0.040


def _pose_matrix(position, orientation) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    transform[:3, 3] = position
    return transform


@dataclass
class FootContact:
    """What one foot senses: the four FSR normal forces (N) and the wrench (N, N*m) in its sole frame."""

    fsr: np.ndarray
    force: np.ndarray
    torque: np.ndarray


class HoapSim:
    """A pybullet world with a ground plane, obstacles and the HOAP-3."""

    def __init__(self, config: SimConfig | None = None, urdf: str | None = None) -> None:
        self.config = config or SimConfig()
        if not (1e-4 <= self.config.physics_dt <= 0.01):
            raise ValueError(f"physics_dt must be within [1e-4, 1e-2] s, got {self.config.physics_dt}")
        self.urdf_path = str(urdf or default_urdf_path())
        load_urdf(self.urdf_path)  # a clear error naming the file before pybullet's terse one
        self.rng = np.random.default_rng(self.config.seed)
        mode = pybullet.GUI if self.config.gui else pybullet.DIRECT
        self.client = pybullet.connect(mode)
        self.time = 0.0
        self.ticks = 0
        self.obstacles: list[int] = []
        self._build_world()
        self.joints = joint_table(self.urdf_path)
        self.lower = np.array([j.lower for j in self.joints])
        self.upper = np.array([j.upper for j in self.joints])
        self.velocity_limits = np.array([j.velocity for j in self.joints])
        self.command = stance_angles()
        self.command_velocity = np.zeros(NUM_JOINTS)
        self.reset()

    def _call(self, function, *args, **kwargs):
        return function(*args, physicsClientId=self.client, **kwargs)

    def _build_world(self) -> None:
        self._call(pybullet.resetSimulation)
        self._call(pybullet.setGravity, 0, 0, -GRAVITY)
        # Pyramid friction: pybullet's cone friction makes the standing CoP chatter by centimetres. A 2 mm
        # contact threshold keeps the raised foot plate out of the solver until it is about to touch.
        self._call(pybullet.setPhysicsEngineParameter, fixedTimeStep=self.config.physics_dt,
                   numSolverIterations=self.config.solver_iterations, numSubSteps=0, enableConeFriction=0,
                   contactBreakingThreshold=0.002)
        plane = self._call(pybullet.createCollisionShape, pybullet.GEOM_PLANE)
        self.ground = self._call(pybullet.createMultiBody, 0, plane)
        self._call(pybullet.changeDynamics, self.ground, -1, lateralFriction=SOLE_FRICTION)
        self.robot = self._call(pybullet.loadURDF, self.urdf_path, [0, 0, 0.3],
                                flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        names = {}
        for i in range(self._call(pybullet.getNumJoints, self.robot)):
            info = self._call(pybullet.getJointInfo, self.robot, i)
            names[info[1].decode()] = i
            names["link:" + info[12].decode()] = i
        self.joint_ids = [names[n] for n in JOINT_NAMES]
        self.link_ids = {k[5:]: v for k, v in names.items() if k.startswith("link:")}
        self.link_ids["base_link"] = -1
        self.fsr_ids = [self.link_ids[n] for n in FSR_LINKS]
        self.imu_id = self.link_ids["imu_link"]
        # Passive joints (none today) and the default velocity motors would fight the position motors.
        self._call(pybullet.setJointMotorControlArray, self.robot, self.joint_ids, pybullet.VELOCITY_CONTROL,
                   forces=[0.0] * NUM_JOINTS)
        base_inertial = self._call(pybullet.getDynamicsInfo, self.robot, -1)
        self._inertial_in_base = _pose_matrix(base_inertial[3], base_inertial[4])

    def add_box(self, x: float, y: float, yaw: float, size: tuple[float, float, float]) -> int:
        """A static box obstacle standing on the floor; size (m) is (length x, width y, height z)."""
        half = [s / 2 for s in size]
        shape = self._call(pybullet.createCollisionShape, pybullet.GEOM_BOX, halfExtents=half)
        visual = self._call(pybullet.createVisualShape, pybullet.GEOM_BOX, halfExtents=half,
                            rgbaColor=[0.55, 0.45, 0.35, 1])
        body = self._call(pybullet.createMultiBody, 0, shape, visual, [x, y, half[2]],
                          pybullet.getQuaternionFromEuler([0, 0, yaw]))
        self.obstacles.append(body)
        return body

    def add_cylinder(self, x: float, y: float, radius: float, height: float) -> int:
        """A static upright cylinder obstacle (m)."""
        shape = self._call(pybullet.createCollisionShape, pybullet.GEOM_CYLINDER, radius=radius, height=height)
        visual = self._call(pybullet.createVisualShape, pybullet.GEOM_CYLINDER, radius=radius, length=height,
                            rgbaColor=[0.45, 0.5, 0.6, 1])
        body = self._call(pybullet.createMultiBody, 0, shape, visual, [x, y, height / 2])
        self.obstacles.append(body)
        return body

    def add_prism(self, pieces: list[np.ndarray], height: float) -> list[int]:
        """A static extruded polygon, given as convex pieces (each an Nx2 array of vertices, m).

        Each piece becomes a static body with a convex mesh collision shape and a matching visual.
        """
        bodies = []
        for piece in pieces:
            piece = np.asarray(piece, dtype=float)
            n = len(piece)
            vertices = [[float(x), float(y), z] for z in (0.0, height) for x, y in piece]
            indices = []
            for k in range(1, n - 1):  # fans over the convex bottom and top faces
                indices += [0, k + 1, k, n, n + k, n + k + 1]
            for k in range(n):  # the side walls
                j = (k + 1) % n
                indices += [k, j, n + j, k, n + j, n + k]
            shape = self._call(pybullet.createCollisionShape, pybullet.GEOM_MESH, vertices=vertices)
            visual = self._call(pybullet.createVisualShape, pybullet.GEOM_MESH, vertices=vertices, indices=indices,
                                rgbaColor=[0.55, 0.45, 0.35, 1])
            body = self._call(pybullet.createMultiBody, 0, shape, visual, [0, 0, 0])
            self.obstacles.append(body)
            bodies.append(body)
        return bodies

    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, q: np.ndarray | None = None,
              height: float | None = None) -> None:
        """Stand the robot at (x, y, yaw) on the floor in posture `q` (default: the stance), at rest.

        `height` (m) is base_link's height for `q` (default: that of the stance).
        """
        q = stance_angles() if q is None else np.asarray(q, dtype=float)
        height = stance_base_height() if height is None else height
        for joint_id, value in zip(self.joint_ids, q, strict=True):
            self._call(pybullet.resetJointState, self.robot, joint_id, float(value), 0.0)
        base = np.eye(4)
        base[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(pybullet.getQuaternionFromEuler([0, 0, yaw]))
                                ).reshape(3, 3)
        base[:3, 3] = [x, y, height + 1e-4]
        inertial = base @ self._inertial_in_base
        orientation = pybullet.getQuaternionFromEuler([0, 0, yaw])
        self._call(pybullet.resetBasePositionAndOrientation, self.robot, inertial[:3, 3].tolist(), orientation)
        self._call(pybullet.resetBaseVelocity, self.robot, [0, 0, 0], [0, 0, 0])
        self.command = q.copy()
        self.command_velocity = np.zeros(NUM_JOINTS)
        self._apply_command()
        self._last_imu_velocity = np.zeros(3)
        self._last_imu_time = self.time

    def set_command(self, q: np.ndarray) -> None:
        """Set the joint position targets (rad, device order) for the next tick, clamped to the limits.

        Like a motor board fed one increment per 1 ms frame, the servo tracks the commanded motion:
        the change since the previous command is its velocity target, so a moving target is followed
        without the lag of a servo that damps towards standing still.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"a command needs {NUM_JOINTS} finite joint angles")
        q = np.clip(quantize(q), self.lower, self.upper)
        # after a gap in the commands the change is a jump, not a velocity: cap it at the joints' limits
        self.command_velocity = np.clip((q - self.command) / self.config.physics_dt, -self.velocity_limits,
                                        self.velocity_limits)
        self.command = q
        self._apply_command()

    def _apply_command(self) -> None:
        # Motor boards take encoder counts: the command resolution is 1/209 degree.
        self._call(pybullet.setJointMotorControlArray, self.robot, self.joint_ids, pybullet.POSITION_CONTROL,
                   targetPositions=self.command.tolist(), targetVelocities=self.command_velocity.tolist(),
                   forces=[j.effort for j in self.joints],
                   positionGains=[self.config.position_gain] * NUM_JOINTS,
                   velocityGains=[self.config.velocity_gain] * NUM_JOINTS)

    def step(self, ticks: int = 1) -> None:
        """Advance the physics by `ticks` steps of `physics_dt`."""
        for _ in range(ticks):
            self._call(pybullet.stepSimulation)
            self.ticks += 1
        self.time = self.ticks * self.config.physics_dt

    # --- sensors -------------------------------------------------------------------------------------

    def joint_positions(self) -> np.ndarray:
        """Encoder readings (rad, device order), quantised to 1/209 degree."""
        states = self._call(pybullet.getJointStates, self.robot, self.joint_ids)
        return quantize(np.array([s[0] for s in states]))

    def joint_velocities_efforts(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint velocities (rad/s) and applied motor torques (N*m), device order."""
        states = self._call(pybullet.getJointStates, self.robot, self.joint_ids)
        return np.array([s[1] for s in states]), np.array([s[3] for s in states])

    def link_pose(self, link: str) -> np.ndarray:
        """Ground-truth pose (4x4) of a URDF link frame in the world."""
        if link == "base_link":
            position, orientation = self._call(pybullet.getBasePositionAndOrientation, self.robot)
            return _pose_matrix(position, orientation) @ np.linalg.inv(self._inertial_in_base)
        state = self._call(pybullet.getLinkState, self.robot, self.link_ids[link], computeForwardKinematics=True)
        return _pose_matrix(state[4], state[5])

    def base_pose(self) -> np.ndarray:
        """Ground-truth pose (4x4) of base_link in the world (the tracking system's `map`)."""
        return self.link_pose("base_link")

    def imu(self) -> tuple[np.ndarray, np.ndarray]:
        """Accelerometer (m/s^2, specific force including gravity) and gyro (rad/s) in imu_link axes.

        The acceleration is the mean over the time since the previous call (the sensor board averages too).
        """
        state = self._call(pybullet.getLinkState, self.robot, self.imu_id, computeLinkVelocity=True,
                           computeForwardKinematics=True)
        rotation = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        velocity, angular = np.array(state[6]), np.array(state[7])
        elapsed = self.time - self._last_imu_time
        accel_world = (velocity - self._last_imu_velocity) / elapsed if elapsed > 0 else np.zeros(3)
        self._last_imu_velocity, self._last_imu_time = velocity, self.time
        noise = self.config.imu_noise
        specific = rotation.T @ (accel_world + np.array([0.0, 0.0, GRAVITY]))
        accel = specific + np.array(noise.accel_bias) + self.rng.normal(0.0, noise.accel_std, 3)
        gyro = rotation.T @ angular + np.array(noise.gyro_bias) + self.rng.normal(0.0, noise.gyro_std, 3)
        return accel, gyro

    def feet(self, noisy: bool = True) -> dict[str, FootContact]:
        """Per foot ("l", "r"): the four FSR forces and the ground reaction wrench in the sole frame."""
        result = {}
        for side in ("l", "r"):
            sole = self.link_pose(f"{side}_sole")
            forces = np.zeros(4)
            total_force, total_torque = np.zeros(3), np.zeros(3)
            for k, site in enumerate(FSR_SITES):
                link = self.link_ids[f"{side}_fsr_{site}"]
                for contact in self._call(pybullet.getContactPoints, self.robot, self.ground, link, -1):
                    normal = np.array(contact[7])  # on the ground, pointing at the robot
                    force = contact[9] * normal + contact[10] * np.array(contact[11]) + contact[12] * np.array(
                        contact[13])
                    forces[k] += contact[9]
                    point = np.array(contact[6])
                    total_force += force
                    total_torque += np.cross(point - sole[:3, 3], force)
            if noisy and self.config.fsr_noise_std > 0:
                forces = np.maximum(forces + self.rng.normal(0.0, self.config.fsr_noise_std, 4), 0.0)
            rotation = sole[:3, :3]
            result[side] = FootContact(forces, rotation.T @ total_force, rotation.T @ total_torque)
        return result

    def contact_cop(self) -> np.ndarray | None:
        """Ground-truth centre of pressure (m, world x y) of all robot-floor contacts; None in the air."""
        points = self._call(pybullet.getContactPoints, self.robot, self.ground)
        total = sum(c[9] for c in points)
        if total <= 1e-6:
            return None
        return sum(c[9] * np.array(c[6][:2]) for c in points) / total

    def centre_of_mass(self) -> np.ndarray:
        """Ground-truth whole-body CoM (m, world)."""
        position, _ = self._call(pybullet.getBasePositionAndOrientation, self.robot)
        total = self._call(pybullet.getDynamicsInfo, self.robot, -1)[0]
        weighted = total * np.array(position)
        for link in self.link_ids.values():
            if link < 0:
                continue
            mass = self._call(pybullet.getDynamicsInfo, self.robot, link)[0]
            weighted += mass * np.array(self._call(pybullet.getLinkState, self.robot, link)[0])
            total += mass
        return weighted / total

    def obstacle_distance(self, max_distance: float = 2.0) -> float:
        """Closest distance (m) between any robot link and any obstacle (negative when penetrating)."""
        best = math.inf
        for body in self.obstacles:
            for point in self._call(pybullet.getClosestPoints, self.robot, body, max_distance):
                best = min(best, point[8])
        return best

    def obstacle_contacts(self) -> int:
        """Number of contact points between the robot and the obstacles right now."""
        return sum(len(self._call(pybullet.getContactPoints, self.robot, body)) for body in self.obstacles)

    def has_fallen(self) -> bool:
        """True when the torso has tipped more than 45 degrees or the pelvis is below 0.12 m."""
        base = self.base_pose()
        return bool(base[2, 2] < math.cos(math.radians(45.0)) or base[2, 3] < 0.12)

    def close(self) -> None:
        """Disconnect from the physics server."""
        if self.client >= 0:
            pybullet.disconnect(self.client)
            self.client = -1
