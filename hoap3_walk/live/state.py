"""`/tf` and `/tf_static` of the live graph: what robot_state_publisher publishes, plus the REP-105 frames.

Built on the recorder's `hoap3_walk.bag.tf.TfGenerator` (joint transforms from the URDF's kinematic
tree): every movable joint goes to `/tf` at each joint_states message, stamped with its header stamp
(simulated time), and every fixed joint to `/tf_static` (transient local, depth 1), as
robot_state_publisher does. Above the robot's root link the tree is REP-105's and REP-120's:

    map -> odom -> base_footprint -> base_link -> every link

- `base_footprint` (REP-120) is on the floor (z = 0 in `map`: the world's floor is flat) at the
  midpoint of the two soles, level, heading the mean of the soles' headings: the pose path_follower
  measures its goal tolerance on (`hoap3_walk.follow.steps.midpoint`) and the walk odometry of
  `hoap3_walk.gait.odometry` estimates in `odom`. The soles come from forward kinematics of the
  measured joints from the tracked base_link.
- `map -> odom` is where the odometry's origin lies in the map. Until the walk odometry comes (the gait's
  `odom`, nav_msgs/Odometry, through `on_odometry`), `odom` is `map` (identity) and `odom ->
  base_footprint` carries the tracked pose, both in the joint_states' `/tf` message. From the first
  odometry on, they are stamped as a localisation node and an odometry source stamp them: at the
  odometry's own stamp, `odom -> base_footprint` the odometry's estimate and `map -> odom` what makes
  the chain end at the tracked base_footprint *of that stamp* (the odometry's drift shows in `map ->
  odom`). They go out in the `/tf` message of the next joint_states (so `/tf` keeps the joint-state rate),
  each pair with its own stamp. The gait's odometry comes up to a few hundred ms after the joint_states
  it was made from (a busy gait process): putting the latest one under the joints' stamp would have
  mixed two instants. `map -> odom` is on `/tf` (it moves), not on `/tf_static`.

All times are the source messages' header stamps; nothing here reads a clock.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hoap3_walk.bag.tf import Stamp, TfGenerator, Transform, transform_from_matrix
from hoap3_walk.follow.steps import midpoint
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.rotations import matrix_from_quaternion
from hoap3_walk.parameter_spec import ParameterSpec

MAP = "map"
ODOM = "odom"
FOOTPRINT = "base_footprint"
SOLES = {"l": "l_sole", "r": "r_sole"}
KEPT_STAMPS = 200  # joint_states stamps (2 s at 100 Hz) an odometry message may come late or early by


def _inverse(transform: np.ndarray) -> np.ndarray:
    result = np.eye(4)
    rotation = transform[:3, :3].T
    result[:3, :3] = rotation
    result[:3, 3] = -rotation @ transform[:3, 3]
    return result


def _stamp_key(stamp: Stamp) -> int:
    """A stamp in whole microseconds."""
    return round((stamp[0] * 1_000_000_000 + stamp[1]) / 1000)


def pose_matrix(position: Sequence[float], orientation: Sequence[float], what: str) -> np.ndarray:
    """4x4 transform of a position (m) and quaternion (x, y, z, w); ValueError if not finite or zero."""
    values = [float(v) for v in (*position, *orientation)]
    if len(values) != 7:
        raise ValueError(f"{what}: needs 3 position and 4 orientation values, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} has a NaN or infinite value")
    x, y, z, w = values[3:]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-9:
        raise ValueError(f"{what} has a zero quaternion")
    matrix = np.eye(4)
    matrix[:3, :3] = matrix_from_quaternion(x / norm, y / norm, z / norm, w / norm)
    matrix[:3, 3] = values[:3]
    return matrix


@dataclass(frozen=True)
class Frames:
    """The REP-105 frame names (a graph with a prefix would change them)."""

    map: str = MAP
    odom: str = ODOM
    footprint: str = FOOTPRINT


STATE_PUBLISHER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec.fixed_at_start(
        "the model is read once, at the start", "urdf_file", "", "URDF of the robot; empty: the packaged HOAP-3"
    ),
)


class StateTransforms:
    """Joint positions, the tracked base pose and (later) the odometry in; `/tf` and `/tf_static` out."""

    def __init__(self, model: RobotModel, frames: Frames | None = None) -> None:
        missing = [link for link in SOLES.values() if link not in model.link_index]
        if missing:
            raise ValueError(f"the robot model has no {', '.join(missing)} link: base_footprint needs both soles")
        self.frames = frames or Frames()
        self.model = model
        fixed = {j.child for j in model.joints.values() if j.kind == "fixed"}
        self.joints = TfGenerator(
            model.joint_transforms,
            fixed,
            root=model.root,
            joint_names=model.joint_names,
            map_frame=self.frames.map,
            odom_frame=self.frames.odom,
        )
        self.base: np.ndarray | None = None  # base_link in map, the tracked pose
        self.footprint_in_odom: Pose2D | None = None  # the odometry's estimate; None: odom = map
        # base_footprint in map at the latest joint_states' stamps, for odometry that comes after them
        # (keyed by the stamp in microseconds: the gait's odometry stamps went through a float and may be 1 ns off)
        self.tracked: OrderedDict[int, np.ndarray] = OrderedDict()
        self.pending: OrderedDict[int, tuple[Pose2D, Stamp]] = OrderedDict()  # odometry before its joint_states
        self.ready: list[Transform] = []  # odometry transforms for the next joint_states' message

    @property
    def unknown_joints(self) -> set[str]:
        """joint_states names the model does not know (ignored)."""
        return self.joints.unknown_joints

    def replace_model(self, model: RobotModel) -> StateTransforms:
        """A state on another model (a new robot_description), keeping positions, pose and odometry."""
        state = StateTransforms(model, self.frames)
        state.joints.positions.update(self.joints.positions)
        state.base, state.footprint_in_odom = self.base, self.footprint_in_odom
        state.tracked, state.pending, state.ready = self.tracked, self.pending, self.ready
        return state

    def static_transforms(self, stamp: Stamp) -> list[Transform]:
        """`/tf_static`: every fixed joint of the robot (map -> odom is on `/tf`)."""
        return [t for t in self.joints.static_transforms(stamp) if t.child != self.frames.odom]

    def on_robot_pose(self, frame_id: str, position: Sequence[float], orientation: Sequence[float]) -> None:
        """The tracked base_link pose (geometry_msgs/PoseStamped in `map`); ValueError, nothing kept, if bad."""
        frame = frame_id.lstrip("/")
        if frame != self.frames.map:
            raise ValueError(f"robot pose is in frame {frame_id!r}, expected {self.frames.map!r}")
        self.base = pose_matrix(position, orientation, "robot pose")

    def set_odometry(self, footprint_in_odom: Pose2D | None) -> None:
        """The latest walk odometry: base_footprint in `odom` (m, rad); ValueError if not finite.

        None: odom is `map` again, in the joints' message.
        """
        if footprint_in_odom is not None and not all(
            math.isfinite(v) for v in (footprint_in_odom.x, footprint_in_odom.y, footprint_in_odom.yaw)
        ):
            raise ValueError(f"odometry pose {footprint_in_odom} is not finite")
        self.footprint_in_odom = footprint_in_odom

    def on_odometry(
        self,
        frame_id: str,
        child_frame_id: str,
        position: Sequence[float],
        orientation: Sequence[float],
        stamp: Stamp,
    ) -> None:
        """The walk odometry (nav_msgs/Odometry: base_footprint in `odom`); ValueError, nothing kept, if bad.

        `map -> odom` and `odom -> base_footprint` at the odometry's stamp come out of the next
        `on_joint_states` (once the joint_states of that stamp came: they need its tracked base_footprint).
        """
        frames = (frame_id.lstrip("/"), child_frame_id.lstrip("/"))
        if frames != (self.frames.odom, self.frames.footprint):
            raise ValueError(
                f"odometry is of {frames[1]!r} in {frames[0]!r}, expected {self.frames.footprint!r} in "
                f"{self.frames.odom!r}"
            )
        pose = Pose2D.from_matrix(pose_matrix(position, orientation, "odometry pose"))
        self.set_odometry(pose)
        key = _stamp_key(stamp)
        if key in self.tracked:
            self.ready.extend(self._odometry_chain(self.tracked[key], pose, stamp))
            return
        self.pending[key] = (pose, stamp)
        while len(self.pending) > KEPT_STAMPS:
            self.pending.popitem(last=False)

    def _odometry_chain(self, footprint_in_map: np.ndarray, in_odom: Pose2D, stamp: Stamp) -> list[Transform]:
        f = self.frames
        in_odom_matrix = in_odom.matrix()
        odom_in_map = footprint_in_map @ _inverse(in_odom_matrix)
        return [
            transform_from_matrix(f.map, f.odom, odom_in_map, stamp),
            transform_from_matrix(f.odom, f.footprint, in_odom_matrix, stamp),
        ]

    def footprint_in_map(self) -> Pose2D | None:
        """base_footprint in `map` from the tracked base and the measured joints (None before a pose)."""
        if self.base is None:
            return None
        poses = self.model.link_poses(self.joints.positions, self.base)
        return midpoint({side: Pose2D.from_matrix(poses[link]) for side, link in SOLES.items()})

    def on_joint_states(self, names: Sequence[str], positions: Sequence[float], stamp: Stamp) -> list[Transform]:
        """`/tf` for one sensor_msgs/JointState: the movable joints, and the REP-105 chain once a pose came.

        ValueError (nothing changed) when names and positions differ in length or a position is not finite.
        """
        result = self.joints.joint_state(names, positions, stamp)
        footprint = self.footprint_in_map()
        if footprint is None or self.base is None:
            return result
        footprint_matrix = footprint.matrix()
        f = self.frames
        key = _stamp_key(stamp)
        self.tracked[key] = footprint_matrix
        while len(self.tracked) > KEPT_STAMPS:
            self.tracked.popitem(last=False)
        if self.footprint_in_odom is None:  # no odometry: odom is map, in this message
            result.append(transform_from_matrix(f.map, f.odom, np.eye(4), stamp))
            result.append(transform_from_matrix(f.odom, f.footprint, footprint_matrix, stamp))
        else:
            pending = self.pending.pop(key, None)
            if pending is not None:
                self.ready.extend(self._odometry_chain(footprint_matrix, *pending))
            result.extend(self.ready)
            self.ready = []
        base_in_footprint = _inverse(footprint_matrix) @ self.base
        result.append(transform_from_matrix(f.footprint, self.model.root, base_in_footprint, stamp))
        return result
