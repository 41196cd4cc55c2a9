"""Walk odometry: `odom -> base_footprint` from the support foot and the measured joints.

A foot that carries the robot does not move on the floor, so the walk can be dead-reckoned from the
feet: one foot, the anchor, has a known pose in `odom`; the measured joint angles (encoders) give, by
forward kinematics of the legs, where base_link and the other foot are relative to it. When the other
foot has landed and becomes the support foot, its pose in `odom` is measured from the anchor's in the
double support just before (both feet flat on the floor, the legs' FK giving their true relative
placement), and it becomes the anchor. This is what walk engines call walk-engine odometry (e.g.
Bit-Bots' `walk_engine_odometry`); it sees what the joints did, including a step that landed short, but
not a foot slipping on the floor. In pybullet a support foot creeps: strafing, it slides some 0.2 mm and
turns some 0.2 degrees per step about one corner pad (measured against the ground truth); the gyro sees
the turn, no sensor here sees the slide, so a strafe's odometry drifts by that (about 1.5 % of the way).

Frames (REP-105, REP-120): `odom` is fixed on the floor where the odometry was reset; base_footprint
is on the floor at the midpoint of the two soles, at their mean heading (as `follow.steps.midpoint`,
which REP-120's "barycenter of the feet projections" is), level; base_link is where the anchor leg's FK
puts it. The twist is base_footprint's, in its own axes, averaged over a window (a walking robot's
feet move in bursts). Covariances are 6x6 in ROS's order (x, y, z, roll, pitch, yaw), the pose's
growing with the distance walked and the angle turned at every support exchange (`OdometryNoise`).
Pure numpy: the node converts messages and publishes nav_msgs/Odometry and the transform.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hoap3_walk.gait.planar import Pose2D, mean_yaw, wrap_angle
from hoap3_walk.model.joints import JOINT_NAMES, LEG_INDICES
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.rotations import rigid_inverse

FLOOR_VARIANCE = 1e-6  # m^2 and rad^2: z, roll and pitch of base_footprint are the floor's (flat, level)
LEG_JOINTS = tuple(JOINT_NAMES[i] for side in ("l", "r") for i in LEG_INDICES[side])


@dataclass(frozen=True)
class OdometryNoise:
    """How uncertain each support exchange makes the anchor's pose (standard deviations).

    Per exchange, the new anchor's position gets `position_per_metre` m per m it moved plus
    `position_floor` m, and its heading `yaw_per_radian` rad per rad it turned, `yaw_per_metre` rad per
    m it moved plus `yaw_floor` rad (without a gyro; with one, its heading wanders by `gyro_yaw`). The
    defaults are wider than what `hoap3-walk bench teleop` measures in pybullet (0.3 % of the distance
    walked at most 0.7 %, the heading within 0.011 rad with the gyro), for a floor that is not a
    simulation's.
    """

    position_per_metre: float = 0.01
    position_floor: float = 2e-4
    yaw_per_radian: float = 0.02
    yaw_per_metre: float = 0.02
    yaw_floor: float = 1e-3
    gyro_yaw: float = 5e-4  # rad/sqrt(s): how fast the gyro's integrated heading wanders (the IMU's white noise)
    twist_linear: float = 0.005  # m/s, standard deviation of the twist's linear part
    twist_angular: float = 0.02  # rad/s, of its turn rate

    def __post_init__(self) -> None:
        """Refuse deviations that are negative or not finite."""
        for name, value in self.__dict__.items():
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"odometry noise {name} = {value} must be a finite number >= 0")


@dataclass(frozen=True)
class OdometryEstimate:
    """The odometry at one time: what nav_msgs/Odometry (`odom` -> `base_footprint`) and /tf carry."""

    time: float  # s
    footprint: Pose2D  # base_footprint in odom (m, rad)
    base: np.ndarray  # 4x4 base_link in odom (m)
    twist: tuple[float, float, float]  # vx, vy (m/s), wz (rad/s) of base_footprint in its own axes
    pose_covariance: np.ndarray  # 6x6, (x, y, z, roll, pitch, yaw), m^2, m rad, rad^2
    twist_covariance: np.ndarray  # 6x6, same order, per s^2
    anchor: str  # the foot the estimate stands on: "l" or "r"

    def footprint_matrix(self) -> np.ndarray:
        """base_footprint in odom as a 4x4 transform (on the floor, level)."""
        return self.footprint.matrix()

    def base_in_footprint(self) -> np.ndarray:
        """base_link in base_footprint (4x4): the transform below base_footprint in /tf."""
        return rigid_inverse(self.footprint.matrix()) @ self.base


def _midpoint(left: Pose2D, right: Pose2D) -> Pose2D:
    """base_footprint of two soles on the floor: their midpoint, at their mean heading."""
    return Pose2D((left.x + right.x) / 2, (left.y + right.y) / 2, mean_yaw(left.yaw, right.yaw))


class WalkOdometry:
    """Dead reckoning of a walk from the support foot and the leg joints' forward kinematics.

    Call `reset` once standing, then `update` with every joint measurement and the gait's support foot.
    """

    def __init__(self, model: RobotModel, noise: OdometryNoise | None = None, twist_window: float = 0.5) -> None:
        if not math.isfinite(twist_window) or not 0.0 < twist_window <= 10.0:
            raise ValueError(f"twist_window = {twist_window} s must lie in (0, 10]")
        missing = [name for name in LEG_JOINTS if name not in model.joint_names]
        if missing or not all(f"{side}_sole" in model.link_index for side in ("l", "r")):
            raise ValueError(f"the robot model lacks the leg joints or sole frames odometry needs: {missing}")
        self.model = model
        self.noise = noise or OdometryNoise()
        self.twist_window = twist_window
        self.anchor = "l"
        self.anchor_pose = Pose2D()  # the anchor sole in odom
        self.covariance = np.zeros((3, 3))  # of the anchor's (x, y, yaw)
        self.time: float | None = None
        self.last_soles: dict[str, np.ndarray] | None = None  # both soles in base_link, last double support
        self.history: deque[tuple[float, Pose2D]] = deque()
        self.exchange_footprint: Pose2D | None = None  # base_footprint at the last support exchange
        self.distance = 0.0  # m base_footprint moved from exchange to exchange, summed
        self.exchanges = 0
        rest = model.link_poses({})
        # the gyro's axes in base_link's (the IMU sits on the torso; the gait holds the waist still)
        self.imu_in_base = (
            (rigid_inverse(rest[model.root]) @ rest["imu_link"])[:3, :3] if "imu_link" in rest else np.eye(3)
        )
        self.heading: float | None = None  # rad, base_link's heading in odom, integrated from the gyro
        self.rate: float | None = None  # rad/s, the last gyro's turn rate about the vertical
        self.gyro_variance = 0.0  # rad^2 the integrated heading has gathered
        self.slip = 0.0  # rad the gyro turned the anchors by, summed (feet slipping about the vertical)
        self.uses_gyro = False

    # --- inputs -------------------------------------------------------------------------------------

    def reset(
        self, time: float, joints: Mapping[str, float] | np.ndarray, footprint: Pose2D | None = None, anchor: str = "l"
    ) -> OdometryEstimate:
        """Start with base_footprint at `footprint` in odom (default: the origin) and the feet as `joints` put them.

        Both feet must be on the floor. `joints` as in `update`; ValueError for bad input.
        """
        self._check_time(time, allow_back=True)
        if anchor not in ("l", "r"):
            raise ValueError(f"anchor must be 'l' or 'r', not {anchor!r}")
        soles = self._soles(joints)
        start = footprint or Pose2D()
        # on the floor, in the anchor sole's frame: base_footprint, the midpoint of the soles
        on_floor = {side: Pose2D.from_matrix(rigid_inverse(soles[anchor]) @ soles[side]) for side in ("l", "r")}
        here = _midpoint(on_floor["l"], on_floor["r"])
        self.anchor = anchor
        self.anchor_pose = start.compose(here.relative(Pose2D()))
        self.covariance = np.zeros((3, 3))
        self.time = None
        self.last_soles = soles
        self.history.clear()
        self.exchange_footprint = None
        self.distance = 0.0
        self.exchanges = 0
        self.heading, self.rate, self.gyro_variance, self.slip, self.uses_gyro = None, None, 0.0, 0.0, False
        return self.update(time, joints, "both")

    def update(
        self, time: float, joints: Mapping[str, float] | np.ndarray, support: str, gyro: np.ndarray | None = None
    ) -> OdometryEstimate:
        """The estimate at `time` (s) from the measured `joints` and the gait's `support` ("l", "r" or "both").

        `joints`: angles (rad) by joint name (at least the 12 leg joints), or an array of the 21 joints in
        device order. A support foot other than the anchor becomes the anchor, placed from the last
        double-support measurement. `gyro`, if given, is the IMU's angular velocity (rad/s, imu_link
        axes): base_link's heading then follows its integral, and the anchor turns with it, which is
        what a support foot slipping about the vertical does (FK alone cannot see that). Pass it to every
        update or to none (an update without it takes FK's heading again). ValueError
        (nothing changed) for NaN, missing joints, a support that is not "l", "r" or "both", a gyro that
        is not 3 finite numbers, or time going back.
        """
        if support not in ("l", "r", "both"):
            raise ValueError(f"support must be 'l', 'r' or 'both', not {support!r}")
        self._check_time(time)
        if gyro is not None:
            gyro = np.asarray(gyro, dtype=float)
            if gyro.shape != (3,) or not np.all(np.isfinite(gyro)):
                raise ValueError(f"gyro must be 3 finite angular velocities (rad/s), got {gyro}")
        soles = self._soles(joints)
        exchanged = support != "both" and support != self.anchor
        if exchanged:
            self._exchange(support, self.last_soles or soles)
        if support == "both":
            self.last_soles = soles
        base = self.anchor_pose.matrix() @ rigid_inverse(soles[self.anchor])  # the anchor sole flat on the floor
        if gyro is not None:
            base = self._follow_gyro(time, base, gyro)
        else:  # the heading is FK's until a gyro comes
            self.heading, self.rate = math.atan2(base[1, 0], base[0, 0]), None
        self.time = time
        in_odom = {side: Pose2D.from_matrix(base @ soles[side]) for side in ("l", "r")}
        footprint = _midpoint(in_odom["l"], in_odom["r"])
        if self.exchange_footprint is None:
            self.exchange_footprint = footprint
        if exchanged:
            # the uncertainty a support exchange adds grows with how far base_footprint went since the last
            self._add_exchange_noise(
                self.exchange_footprint.distance(footprint),
                abs(wrap_angle(footprint.yaw - self.exchange_footprint.yaw)),
            )
            self.exchange_footprint = footprint
        twist = self._twist(time, footprint)
        return OdometryEstimate(
            time, footprint, base, twist, self._pose_covariance(footprint), self._twist_covariance(twist), self.anchor
        )

    # --- internals ----------------------------------------------------------------------------------

    def _check_time(self, time: float, allow_back: bool = False) -> None:
        if not isinstance(time, (int, float)) or not math.isfinite(time):
            raise ValueError(f"time {time} is not a finite number")
        if not allow_back and self.time is not None and time < self.time:
            raise ValueError(f"time went back from {self.time} s to {time} s: reset the odometry")

    def _soles(self, joints: Mapping[str, float] | np.ndarray) -> dict[str, np.ndarray]:
        """Both sole frames in base_link (4x4) by forward kinematics of the measured joints."""
        if isinstance(joints, np.ndarray):
            if joints.shape != (len(JOINT_NAMES),):
                raise ValueError(
                    f"joints as an array must hold the {len(JOINT_NAMES)} joints in device order, "
                    f"got shape {joints.shape}"
                )
            values = dict(zip(JOINT_NAMES, (float(v) for v in joints), strict=True))
        else:
            missing = [name for name in LEG_JOINTS if name not in joints]
            if missing:
                raise ValueError(f"joints lack {missing}")
            values = {name: float(joints[name]) for name in LEG_JOINTS}
        if not all(math.isfinite(values[name]) for name in LEG_JOINTS):
            raise ValueError("joints hold a NaN or infinite angle")
        return {side: self.model.link_pose(f"{side}_sole", values) for side in ("l", "r")}

    def _follow_gyro(self, time: float, base: np.ndarray, gyro: np.ndarray) -> np.ndarray:
        """Turn the anchor (about its sole) so that base_link's heading is the gyro's integral; the new base_link."""
        rate = float((base[:3, :3] @ self.imu_in_base @ gyro)[2])  # the turn rate about the vertical
        heading = math.atan2(base[1, 0], base[0, 0])
        if self.heading is None or self.time is None:
            self.heading = heading
        else:
            elapsed = time - self.time
            mean_rate = rate if self.rate is None else 0.5 * (self.rate + rate)  # trapezoid after the first
            self.heading = wrap_angle(self.heading + mean_rate * elapsed)
            self.gyro_variance += self.noise.gyro_yaw**2 * elapsed
        self.rate = rate
        slip = wrap_angle(self.heading - heading)
        anchor = self.anchor_pose
        self.anchor_pose = Pose2D(anchor.x, anchor.y, wrap_angle(anchor.yaw + slip))
        self.slip += slip
        self.uses_gyro = True
        return self.anchor_pose.matrix() @ rigid_inverse(anchor.matrix()) @ base

    def _exchange(self, new_anchor: str, soles: dict[str, np.ndarray]) -> None:
        """The support passes to `new_anchor`: its pose in odom from the anchor's through the legs' FK."""
        # the new anchor on the floor in the old one's frame (the old sole flat: its frame is the floor's)
        step = Pose2D.from_matrix(rigid_inverse(soles[self.anchor]) @ soles[new_anchor])
        old = self.anchor_pose
        c, s = math.cos(old.yaw), math.sin(old.yaw)
        jacobian = np.array(
            [[1.0, 0.0, -s * step.x - c * step.y], [0.0, 1.0, c * step.x - s * step.y], [0.0, 0.0, 1.0]]
        )
        self.covariance = jacobian @ self.covariance @ jacobian.T
        self.anchor_pose = old.compose(step)
        self.anchor = new_anchor
        self.exchanges += 1

    def _add_exchange_noise(self, travel: float, turn: float) -> None:
        """Grow the anchor's covariance for an exchange after `travel` (m) and `turn` (rad) of base_footprint."""
        n = self.noise
        position = n.position_per_metre * travel + n.position_floor
        yaw = n.yaw_floor if self.uses_gyro else n.yaw_per_radian * turn + n.yaw_per_metre * travel + n.yaw_floor
        self.covariance = self.covariance + np.diag([position**2, position**2, yaw**2])
        self.distance += travel

    def _twist(self, time: float, footprint: Pose2D) -> tuple[float, float, float]:
        self.history.append((time, footprint))
        while len(self.history) > 2 and self.history[1][0] <= time - self.twist_window:
            self.history.popleft()
        then, earlier = self.history[0]
        elapsed = time - then
        if elapsed <= 1e-9:
            return 0.0, 0.0, 0.0
        moved = earlier.relative(footprint)
        # the displacement over the window, in the axes base_footprint had half way through it
        half = wrap_angle(moved.yaw) / 2
        c, s = math.cos(half), math.sin(half)
        return (
            (c * moved.x + s * moved.y) / elapsed,
            (-s * moved.x + c * moved.y) / elapsed,
            wrap_angle(moved.yaw) / elapsed,
        )

    def _pose_covariance(self, footprint: Pose2D) -> np.ndarray:
        """6x6 of base_footprint: the anchor's, carried to the footprint, and the floor's for z, roll, pitch."""
        lever = self.anchor_pose.relative(footprint)
        c, s = math.cos(self.anchor_pose.yaw), math.sin(self.anchor_pose.yaw)
        jacobian = np.array(
            [[1.0, 0.0, -s * lever.x - c * lever.y], [0.0, 1.0, c * lever.x - s * lever.y], [0.0, 0.0, 1.0]]
        )
        planar = jacobian @ self.covariance @ jacobian.T
        n = self.noise
        planar = planar + np.diag([n.position_floor**2, n.position_floor**2, n.yaw_floor**2 + self.gyro_variance])
        full = np.diag([0.0, 0.0, FLOOR_VARIANCE, FLOOR_VARIANCE, FLOOR_VARIANCE, 0.0])
        index = [0, 1, 5]
        full[np.ix_(index, index)] += planar
        return full

    def _twist_covariance(self, twist: tuple[float, float, float]) -> np.ndarray:
        n = self.noise
        linear = n.twist_linear**2 + (n.position_per_metre * math.hypot(twist[0], twist[1])) ** 2
        angular = n.twist_angular**2 + (n.yaw_per_radian * twist[2]) ** 2
        return np.diag([linear, linear, FLOOR_VARIANCE, FLOOR_VARIANCE, FLOOR_VARIANCE, angular])
