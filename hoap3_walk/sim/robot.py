"""The simulated HOAP-3 in pybullet: motors, encoders, IMU, foot pressure sensors, ground truth.

Motors run under position control, and the tracking system of the paper's §VI gives the ground truth.

Time advances only through `step()`, one physics step (default 1 ms, the motor boards' frame) at a
time, so the simulation is deterministic and as fast as the machine allows; pacing against the wall
clock is the node's job. Joint arrays are in device order (`hoap3_walk.model.joints.JOINT_NAMES`).

pybullet gets the URDF with its fixed links folded into the links that carry them (exact masses,
centres of mass and inertias, the same shapes at the same places), except the FSR pads: each
constraint row (motor, contact, joint limit) costs pybullet time in proportion to the number of links,
and this leaves 29 of the 36. Every URDF frame stays available (`link_pose`).
"""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pybullet

from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS, joint_table, quantize, stance_angles, stance_base_height
from hoap3_walk.model.rotations import rigid_inverse
from hoap3_walk.model.urdf import UrdfError, UrdfModel, load_urdf, rpy_matrix
from hoap3_walk.resources import urdf_path as default_urdf_path

GRAVITY = 9.81  # m/s^2
FSR_SITES = ("front_outer", "front_inner", "back_outer", "back_inner")
FSR_LINKS = tuple(f"{side}_fsr_{site}" for side in ("l", "r") for site in FSR_SITES)
SOLE_FRICTION = 0.7  # hoap3_facts.md (MC)
# The URDF's limits are the manual's minus 1 deg (hoap3_facts.md, MAN: "stay 1 deg inside"); the
# mechanical stops, which pybullet simulates, are the manual's own.
STOP_MARGIN = math.radians(1.0)  # rad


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


def _pose_matrix(position, orientation) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    transform[:3, 3] = position
    return transform


def _compose(position, orientation, frame: tuple[tuple, tuple]) -> tuple[list[float], list[float]]:
    """Rotation (row-major, 9) and translation (3) of the pose (position, quaternion) times `frame`.

    `frame` is (rotation row-major, translation). Plain floats: right after a physics step numpy's calls
    run from cold caches and cost several times this arithmetic.
    """
    a = pybullet.getMatrixFromQuaternion(orientation)
    b, u = frame
    rotation = [a[i] * b[j] + a[i + 1] * b[j + 3] + a[i + 2] * b[j + 6] for i in (0, 3, 6) for j in (0, 1, 2)]
    translation = [position[k] + a[3 * k] * u[0] + a[3 * k + 1] * u[1] + a[3 * k + 2] * u[2] for k in (0, 1, 2)]
    return rotation, translation


def _transposed_times(rotation: list[float], vector) -> list[float]:
    """rotation.T @ vector for a row-major 3x3 rotation."""
    return [rotation[j] * vector[0] + rotation[j + 3] * vector[1] + rotation[j + 6] * vector[2] for j in (0, 1, 2)]


# --- the URDF as pybullet gets it: fixed links folded into the links that carry them ---------------------------


def _rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (rad) of a rotation matrix (the inverse of `rpy_matrix`)."""
    pitch = math.atan2(-rotation[2, 0], math.hypot(rotation[0, 0], rotation[1, 0]))
    if math.hypot(rotation[0, 0], rotation[1, 0]) < 1e-12:  # gimbal lock: put it all in roll
        return math.atan2(-rotation[1, 2], rotation[1, 1]), pitch, 0.0
    return math.atan2(rotation[2, 1], rotation[2, 2]), pitch, math.atan2(rotation[1, 0], rotation[0, 0])


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _element_origin(element: ET.Element, where: str) -> np.ndarray:
    """The 4x4 transform of an element's <origin> (identity when it has none)."""
    transform = np.eye(4)
    origin = element.find("origin")
    if origin is None:
        return transform
    try:
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    except ValueError as error:
        raise UrdfError(f"{where}: origin is not a number list") from error
    if len(xyz) != 3 or len(rpy) != 3 or not np.all(np.isfinite(xyz + rpy)):
        raise UrdfError(f"{where}: origin needs 3 finite numbers in xyz and in rpy")
    transform[:3, 3] = xyz
    transform[:3, :3] = rpy_matrix(*rpy)
    return transform


def _set_origin(element: ET.Element, transform: np.ndarray, first: bool = True) -> None:
    origin = element.find("origin")
    if origin is None:
        origin = ET.Element("origin")
        element.insert(0 if first else len(element), origin)
    origin.set("xyz", _numbers(transform[:3, 3]))
    origin.set("rpy", _numbers(_rpy(transform[:3, :3])))


def _contact_key(link: ET.Element) -> tuple:
    """A link's <contact> parameters, comparable (empty without any)."""
    contact = link.find("contact")
    return () if contact is None else tuple(sorted((c.tag, tuple(sorted(c.attrib.items()))) for c in contact))


def _joint_link(joint: ET.Element, tag: str, source: str) -> tuple[ET.Element, str]:
    """A joint's <parent> or <child> (`tag`) and the link it names; UrdfError when either is missing."""
    element = joint.find(tag)
    link = None if element is None else element.get("link")
    if element is None or link is None:
        raise UrdfError(f"{source}: joint {joint.get('name')} needs <{tag} link=...>")
    return element, link


def fold_fixed_links(
    model: UrdfModel, source: str, keep: Iterable[str] = ()
) -> tuple[str, dict[str, tuple[str, np.ndarray]]]:
    """The URDF of `model` with its fixed links, except those in `keep`, folded into their parents.

    A folded link becomes part of its nearest ancestor that stays a link: masses add up, the centre of
    mass and the inertia about it are the exact composite ones, visuals and collisions keep their places.
    A fixed link whose <contact> parameters are not its parent's stays a link. Relative mesh paths become
    absolute, so the text loads from anywhere. Returns the text and, for every link of `model`, (the link
    it is part of, its frame in that link's frame as a 4x4 transform).
    """
    root = ET.fromstring(model.text)
    elements: dict[str, ET.Element] = {}
    for link in root.findall("link"):
        link_name = link.get("name")
        if not link_name:
            raise UrdfError(f"{source}: a <link> has no name")
        elements[link_name] = link
    parent_joint = {joint.child: joint for joint in model.joints}
    unknown = sorted(set(keep) - set(elements))
    if unknown:
        raise UrdfError(f"{source}: no links {unknown} to keep")
    kept = {model.root} | {j.child for j in model.joints if j.kind != "fixed"} | set(keep)
    placed: dict[str, tuple[str, np.ndarray]] = {}

    def place(name: str) -> tuple[str, np.ndarray]:
        if name not in placed:
            target, frame = name, np.eye(4)
            if name not in kept:
                joint = parent_joint[name]
                target, frame = place(joint.parent)
                if _contact_key(elements[name]) != _contact_key(elements[target]):
                    kept.add(name)  # pybullet's contact parameters are per link: it keeps its own
                    target, frame = name, np.eye(4)
                else:
                    frame = frame @ joint.origin
            placed[name] = (target, frame)
        return placed[name]

    parts: dict[str, list[tuple[str, np.ndarray]]] = {}
    for name in elements:
        target, frame = place(name)
        if target != name:
            parts.setdefault(target, []).append((name, frame))
    for target, folded in parts.items():
        element = elements[target]
        inertials = [(model.links[target], np.eye(4))] + [(model.links[n], frame) for n, frame in folded]
        inertials = [(inertial, frame) for inertial, frame in inertials if inertial is not None]
        for name, frame in folded:
            for tag in ("visual", "collision"):
                for shape in elements[name].findall(tag):
                    _set_origin(shape, frame @ _element_origin(shape, f"{source}: link {name} {tag}"))
                    element.append(shape)
        if not inertials:
            continue
        mass = sum(inertial.mass for inertial, _ in inertials)
        centres = [frame[:3, :3] @ inertial.com + frame[:3, 3] for inertial, frame in inertials]
        com = (
            sum(inertial.mass * c for (inertial, _), c in zip(inertials, centres, strict=True)) / mass
            if mass > 0
            else np.zeros(3)
        )
        inertia = np.zeros((3, 3))
        for (inertial, frame), centre in zip(inertials, centres, strict=True):
            offset = centre - com  # parallel axes
            inertia += frame[:3, :3] @ inertial.inertia @ frame[:3, :3].T + inertial.mass * (
                offset @ offset * np.eye(3) - np.outer(offset, offset)
            )
        # In principal axes: pybullet would diagonalise a full tensor itself, iteratively, and its inertial
        # frame (hence the link frame it reports) would be off by some 1e-7 rad.
        axes, moments = np.eye(3), np.diag(inertia).copy()
        if np.any(inertia[~np.eye(3, dtype=bool)] != 0.0):
            moments, axes = np.linalg.eigh(inertia)
            if np.linalg.det(axes) < 0:
                axes[:, 0] = -axes[:, 0]
        for old in element.findall("inertial"):
            element.remove(old)
        new = ET.Element("inertial")
        ET.SubElement(new, "origin", xyz=_numbers(com), rpy=_numbers(_rpy(axes)))
        ET.SubElement(new, "mass", value=repr(float(mass)))
        ET.SubElement(
            new,
            "inertia",
            ixx=repr(float(moments[0])),
            ixy="0",
            ixz="0",
            iyy=repr(float(moments[1])),
            iyz="0",
            izz=repr(float(moments[2])),
        )
        element.insert(0, new)
    for joint in root.findall("joint"):
        _, child = _joint_link(joint, "child", source)
        if child not in kept:
            root.remove(joint)
            continue
        parent, parent_link = _joint_link(joint, "parent", source)
        target, frame = place(parent_link)
        if target != parent_link:  # a kept link hanging from a folded one
            parent.set("link", target)
            _set_origin(joint, frame @ _element_origin(joint, f"{source}: joint {joint.get('name')}"), first=False)
    for name, element in elements.items():
        if name not in kept:
            root.remove(element)
    base = Path(source).resolve().parent
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename and "://" not in filename and not Path(filename).is_absolute():
            mesh.set("filename", str(base / filename))
    return ET.tostring(root, encoding="unicode"), {name: place(name) for name in elements}


def with_mechanical_stops(text: str, margin: float = STOP_MARGIN) -> str:
    """The URDF text with every revolute joint's limits widened by `margin` (rad) on both sides.

    Commands are clamped to the URDF's limits, so a joint reaches a stop only when something pushes it
    past its command; at a limit (the arms hanging, the waist upright) it then rests 1 deg short of the
    stop, as on the robot, and pybullet solves no joint-limit constraint row for it.
    """
    root = ET.fromstring(text)
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") != "revolute" or limit is None:
            continue
        limit.set("lower", repr(float(limit.get("lower", "0")) - margin))
        limit.set("upper", repr(float(limit.get("upper", "0")) + margin))
    return ET.tostring(root, encoding="unicode")


@dataclass
class FootContact:
    """What one foot senses: the four FSR normal forces (N) and the wrench (N, N*m) in its sole frame."""

    fsr: np.ndarray
    force: np.ndarray
    torque: np.ndarray


class HoapSim:
    """A pybullet world with a ground plane, obstacles and the HOAP-3."""

    KEEP_LINKS: tuple[str, ...] = FSR_LINKS  # fixed links that are not folded into their parents

    def __init__(self, config: SimConfig | None = None, urdf: str | None = None) -> None:
        self.config = config or SimConfig()
        if not (1e-4 <= self.config.physics_dt <= 0.01):
            raise ValueError(f"physics_dt must be within [1e-4, 1e-2] s, got {self.config.physics_dt}")
        self.urdf_path = str(urdf or default_urdf_path())
        model = load_urdf(self.urdf_path)  # a clear error naming the file before pybullet's terse one
        missing = [n for n in (*FSR_LINKS, "l_sole", "r_sole", "imu_link") if n not in model.links]
        if missing:
            raise UrdfError(f"{self.urdf_path}: the simulated sensors need the links {missing}")
        # The FSR pads stay links of their own: pybullet's contact breaking threshold scales with the size of
        # a link's collision compound, so pads folded into one foot compound would touch down differently.
        folded, self._frames_by_name = fold_fixed_links(model, self.urdf_path, keep=self.KEEP_LINKS)
        self._folded_urdf = with_mechanical_stops(folded)
        self._root_link = model.root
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
        # constant arguments of every motor command, built once
        self._motor_forces = [j.effort for j in self.joints]
        self._position_gains = [self.config.position_gain] * NUM_JOINTS
        self._velocity_gains = [self.config.velocity_gain] * NUM_JOINTS
        self.command = stance_angles()
        self.command_velocity = np.zeros(NUM_JOINTS)
        self.reset()

    def _call(self, function, *args, **kwargs):
        return function(*args, physicsClientId=self.client, **kwargs)

    def _build_world(self) -> None:
        self._call(pybullet.resetSimulation)
        self._call(pybullet.setGravity, 0, 0, -GRAVITY)
        # Pyramid friction: pybullet's cone friction makes the standing CoP chatter by centimetres. The contact
        # breaking threshold is a factor on each collision shape's size (Bullet's relative threshold): 0.002
        # keeps a pad's contacts up to some 0.025 mm above the floor, the foot plate's up to about 0.2 mm.
        self._call(
            pybullet.setPhysicsEngineParameter,
            fixedTimeStep=self.config.physics_dt,
            numSolverIterations=self.config.solver_iterations,
            numSubSteps=0,
            enableConeFriction=0,
            contactBreakingThreshold=0.002,
        )
        plane = self._call(pybullet.createCollisionShape, pybullet.GEOM_PLANE)
        self.ground = self._call(pybullet.createMultiBody, 0, plane)
        self._call(pybullet.changeDynamics, self.ground, -1, lateralFriction=SOLE_FRICTION)
        with tempfile.TemporaryDirectory(prefix="hoap3_sim_") as folder:  # loadURDF reads files only
            folded = Path(folder) / Path(self.urdf_path).name
            folded.write_text(self._folded_urdf)
            self.robot = self._call(
                pybullet.loadURDF, str(folded), [0, 0, 0.3], flags=pybullet.URDF_USE_INERTIA_FROM_FILE
            )
        names = {}
        link_index = {self._root_link: -1}
        for i in range(self._call(pybullet.getNumJoints, self.robot)):
            info = self._call(pybullet.getJointInfo, self.robot, i)
            names[info[1].decode()] = i
            link_index[info[12].decode()] = i
        self.joint_ids = [names[n] for n in JOINT_NAMES]
        # Every URDF frame: (pybullet link that carries it, its pose in that link's centre-of-mass frame).
        # From the centre of mass because pybullet hands out link frames in single precision (1e-7).
        self._frames = {}  # name -> (pybullet link, (rotation row-major, translation) from its CoM frame)
        for name, (carrier, frame) in self._frames_by_name.items():
            info = self._call(pybullet.getDynamicsInfo, self.robot, link_index[carrier])
            offset = rigid_inverse(_pose_matrix(info[3], info[4])) @ frame
            self._frames[name] = (link_index[carrier], (tuple(offset[:3, :3].ravel()), tuple(offset[:3, 3])))
        self.link_ids = {name: index for name, (index, _) in self._frames.items()}  # the carrying pybullet link
        self._sole_carriers = [self._frames["l_sole"][0], self._frames["r_sole"][0]]
        # pybullet link of each pad -> (foot, index in FSR_SITES)
        self._pads = {link_index[name]: (k // 4, k % 4) for k, name in enumerate(FSR_LINKS)}
        self._bodies = sorted(set(link_index.values()))
        self._masses = np.array([self._call(pybullet.getDynamicsInfo, self.robot, i)[0] for i in self._bodies])
        # Passive joints (none today) and the default velocity motors would fight the position motors.
        self._call(
            pybullet.setJointMotorControlArray,
            self.robot,
            self.joint_ids,
            pybullet.VELOCITY_CONTROL,
            forces=[0.0] * NUM_JOINTS,
        )
        base_inertial = self._call(pybullet.getDynamicsInfo, self.robot, -1)
        self._inertial_in_base = _pose_matrix(base_inertial[3], base_inertial[4])

    def add_box(self, x: float, y: float, yaw: float, size: tuple[float, float, float]) -> int:
        """A static box obstacle standing on the floor; size (m) is (length x, width y, height z)."""
        half = [s / 2 for s in size]
        shape = self._call(pybullet.createCollisionShape, pybullet.GEOM_BOX, halfExtents=half)
        visual = self._call(
            pybullet.createVisualShape, pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.55, 0.45, 0.35, 1]
        )
        body = self._call(
            pybullet.createMultiBody, 0, shape, visual, [x, y, half[2]], pybullet.getQuaternionFromEuler([0, 0, yaw])
        )
        self.obstacles.append(body)
        return body

    def add_cylinder(self, x: float, y: float, radius: float, height: float) -> int:
        """A static upright cylinder obstacle (m)."""
        shape = self._call(pybullet.createCollisionShape, pybullet.GEOM_CYLINDER, radius=radius, height=height)
        visual = self._call(
            pybullet.createVisualShape,
            pybullet.GEOM_CYLINDER,
            radius=radius,
            length=height,
            rgbaColor=[0.45, 0.5, 0.6, 1],
        )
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
            visual = self._call(
                pybullet.createVisualShape,
                pybullet.GEOM_MESH,
                vertices=vertices,
                indices=indices,
                rgbaColor=[0.55, 0.45, 0.35, 1],
            )
            body = self._call(pybullet.createMultiBody, 0, shape, visual, [0, 0, 0])
            self.obstacles.append(body)
            bodies.append(body)
        return bodies

    def reconfigure_sensors(self, config: SimConfig, reseed: bool = False) -> None:
        """Take `config`'s IMU noise and biases, FSR noise and seed; `reseed` restarts the noise from the seed."""
        self.config = replace(
            self.config, imu_noise=config.imu_noise, fsr_noise_std=config.fsr_noise_std, seed=config.seed
        )
        if reseed:
            self.rng = np.random.default_rng(self.config.seed)

    def reset(
        self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, q: np.ndarray | None = None, height: float | None = None
    ) -> None:
        """Stand the robot at (x, y, yaw) on the floor in posture `q` (default: the stance), at rest.

        `height` (m) is base_link's height for `q` (default: that of the stance).
        """
        q = stance_angles() if q is None else np.asarray(q, dtype=float)
        height = stance_base_height() if height is None else height
        for joint_id, value in zip(self.joint_ids, q, strict=True):
            self._call(pybullet.resetJointState, self.robot, joint_id, float(value), 0.0)
        base = np.eye(4)
        base[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(pybullet.getQuaternionFromEuler([0, 0, yaw]))).reshape(
            3, 3
        )
        base[:3, 3] = [x, y, height + 1e-4]
        inertial = base @ self._inertial_in_base
        orientation = pybullet.getQuaternionFromEuler([0, 0, yaw])
        self._call(pybullet.resetBasePositionAndOrientation, self.robot, inertial[:3, 3].tolist(), orientation)
        self._call(pybullet.resetBaseVelocity, self.robot, [0, 0, 0], [0, 0, 0])
        self.command = q.copy()
        self.command_velocity = np.zeros(NUM_JOINTS)
        self._apply_command()
        self._holding = True  # motors at rest on `q`
        self._last_request: bytes | None = None  # the angles of the last command() (none since the reset)
        self._last_imu_velocity = [0.0, 0.0, 0.0]
        self._last_imu_time = self.time

    def set_command(self, q: np.ndarray) -> None:
        """Set the joint position targets (rad, device order) for the next tick, clamped to the limits.

        Like a motor board fed one increment per 1 ms frame, the servo tracks the commanded motion:
        the change since the previous command is its velocity target, so a moving target is followed
        without the lag of a servo that damps towards standing still.
        """
        q = np.asarray(q, dtype=float)
        if q.shape == (NUM_JOINTS,) and self._holding and q.tobytes() == self._last_request:
            return  # the same angles again, held still: the motors have these targets already
        if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"a command needs {NUM_JOINTS} finite joint angles")
        request = q.tobytes()
        # (minimum/maximum: np.clip's own overhead is several times theirs on 21 numbers)
        q = np.minimum(np.maximum(quantize(q), self.lower), self.upper)
        # after a gap in the commands the change is a jump, not a velocity: cap it at the joints' limits
        velocity = np.minimum(
            np.maximum((q - self.command) / self.config.physics_dt, -self.velocity_limits), self.velocity_limits
        )
        holding = not velocity.any()
        if not (holding and self._holding and np.array_equal(q, self.command)):  # else: no new targets
            self.command, self.command_velocity = q, velocity
            self._apply_command()
        self._holding, self._last_request = holding, request

    def _apply_command(self) -> None:
        # Motor boards take encoder counts: the command resolution is 1/209 degree.
        self._call(
            pybullet.setJointMotorControlArray,
            self.robot,
            self.joint_ids,
            pybullet.POSITION_CONTROL,
            targetPositions=self.command.tolist(),
            targetVelocities=self.command_velocity.tolist(),
            forces=self._motor_forces,
            positionGains=self._position_gains,
            velocityGains=self._velocity_gains,
        )

    def step(self, ticks: int = 1) -> None:
        """Advance the physics by `ticks` steps of `physics_dt`."""
        step, client = pybullet.stepSimulation, self.client
        for _ in range(ticks):
            step(physicsClientId=client)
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
        if link not in self._frames:
            raise KeyError(f"no link {link!r} in {self.urdf_path}")
        index, frame = self._frames[link]
        if index < 0:
            position, orientation = self._call(pybullet.getBasePositionAndOrientation, self.robot)
        else:
            position, orientation = self._call(pybullet.getLinkState, self.robot, index, computeForwardKinematics=True)[
                :2
            ]
        r, t = _compose(position, orientation, frame)
        return np.array(
            [[r[0], r[1], r[2], t[0]], [r[3], r[4], r[5], t[1]], [r[6], r[7], r[8], t[2]], [0.0, 0.0, 0.0, 1.0]]
        )

    def base_pose(self) -> np.ndarray:
        """Ground-truth pose (4x4) of base_link in the world (the tracking system's `map`)."""
        return self.link_pose(self._root_link)

    def imu(self) -> tuple[np.ndarray, np.ndarray]:
        """Accelerometer (m/s^2, specific force including gravity) and gyro (rad/s) in imu_link axes.

        The acceleration is the mean over the time since the previous call (the sensor board averages too).
        """
        rotation, velocity, angular = self._imu_site()
        elapsed = self.time - self._last_imu_time
        last = self._last_imu_velocity
        # specific force: what the accelerometer feels is the acceleration plus the floor's push against g
        accel_world = [(velocity[k] - last[k]) / elapsed for k in (0, 1, 2)] if elapsed > 0 else [0.0, 0.0, 0.0]
        accel_world[2] += GRAVITY
        self._last_imu_velocity, self._last_imu_time = velocity, self.time
        noise = self.config.imu_noise
        # one draw for both (the same numbers as an accelerometer draw, then a gyro draw)
        white = self.rng.normal(0.0, (noise.accel_std,) * 3 + (noise.gyro_std,) * 3).tolist()
        accel = [
            f + b + n
            for f, b, n in zip(_transposed_times(rotation, accel_world), noise.accel_bias, white[:3], strict=True)
        ]
        gyro = [
            w + b + n for w, b, n in zip(_transposed_times(rotation, angular), noise.gyro_bias, white[3:], strict=True)
        ]
        return np.array(accel), np.array(gyro)

    def _imu_site(self) -> tuple[list[float], list[float], tuple]:
        """imu_link's orientation (row-major 3x3), linear and angular velocity (m/s, rad/s), world axes."""
        index, frame = self._frames["imu_link"]
        state = self._call(
            pybullet.getLinkState, self.robot, index, computeLinkVelocity=True, computeForwardKinematics=True
        )
        rotation, site = _compose(state[0], state[1], frame)
        # pybullet gives the velocity of the carrying link's centre of mass: v_site = v_com + w x (site - com)
        (wx, wy, wz), (vx, vy, vz), com = state[7], state[6], state[0]
        rx, ry, rz = site[0] - com[0], site[1] - com[1], site[2] - com[2]
        return rotation, [vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx], state[7]

    def feet(self, noisy: bool = True) -> dict[str, FootContact]:
        """Per foot ("l", "r"): the four FSR forces and the ground reaction wrench in the sole frame.

        Each FSR reads the normal force of the floor on its pad; the wrench is that of the pads' contacts.
        """
        soles = self._call(pybullet.getLinkStates, self.robot, self._sole_carriers, computeForwardKinematics=True)
        poses = [
            _compose(state[0], state[1], self._frames[f"{side}_sole"][1])
            for side, state in zip(("l", "r"), soles, strict=True)
        ]
        forces = [[0.0] * 4, [0.0] * 4]
        sums = [[0.0] * 6, [0.0] * 6]  # force x y z, torque x y z about the sole origin, world axes
        # A handful of contacts: plain float arithmetic beats numpy's per-call overhead here.
        for contact in self._call(pybullet.getContactPoints, self.robot, self.ground):
            pad = self._pads.get(contact[3])
            if pad is None:  # not a pad (the plate, a fallen robot's body): no FSR reads it
                continue
            foot, site = pad
            normal, (n, d1, d2), f1, f2 = contact[9], (contact[7], contact[11], contact[13]), contact[10], contact[12]
            fx = normal * n[0] + f1 * d1[0] + f2 * d2[0]  # n: on the floor, pointing at the robot
            fy = normal * n[1] + f1 * d1[1] + f2 * d2[1]
            fz = normal * n[2] + f1 * d1[2] + f2 * d2[2]
            origin = poses[foot][1]
            px, py, pz = contact[6][0] - origin[0], contact[6][1] - origin[1], contact[6][2] - origin[2]
            total = sums[foot]
            total[0] += fx
            total[1] += fy
            total[2] += fz
            total[3] += py * fz - pz * fy
            total[4] += pz * fx - px * fz
            total[5] += px * fy - py * fx
            forces[foot][site] += normal
        if noisy and self.config.fsr_noise_std > 0:  # one draw for both feet, l then r
            white = self.rng.normal(0.0, self.config.fsr_noise_std, 8).tolist()
            forces = [
                [max(f + n, 0.0) for f, n in zip(forces[foot], white[4 * foot : 4 * foot + 4], strict=True)]
                for foot in (0, 1)
            ]
        result = {}
        for foot, side in enumerate(("l", "r")):
            fsr = np.array(forces[foot])
            rotation, total = poses[foot][0], sums[foot]
            result[side] = FootContact(
                fsr, np.array(_transposed_times(rotation, total[:3])), np.array(_transposed_times(rotation, total[3:]))
            )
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
        links = self._bodies[1:]  # after the base (-1)
        centres = [position] + [
            state[0] for state in self._call(pybullet.getLinkStates, self.robot, links, computeForwardKinematics=True)
        ]
        return self._masses @ np.array(centres) / self._masses.sum()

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
