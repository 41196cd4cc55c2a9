"""Conversions between core values and hoap3_walk_msgs (docs/interfaces.md), both ways.

Messages to core: every function checks what it reads and raises ValueError with the reason (a field
that is not finite, a side or enum value that does not exist, a tilted sole, arrays of the wrong length),
so that a node can refuse the message whole and log why. Core to messages: the values are taken as the
core made them. Times are simulated seconds (s); lengths m; angles rad; forces N.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Point32, Polygon, Pose, PoseStamped, Quaternion, TransformStamped, Twist, Vector3
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage

from hoap3_walk.bag.tf import Transform
from hoap3_walk.balance.cop import FSR_ORDER
from hoap3_walk.follow.follower import FollowState, FollowStatus
from hoap3_walk.follow.runner import PlanPose, StatusReport
from hoap3_walk.gait.commands import Velocity
from hoap3_walk.gait.envelope import SIDEWAYS_FRACTIONS, EnvelopeResult, Limit, VelocityEnvelope
from hoap3_walk.gait.footsteps import Footstep
from hoap3_walk.gait.generator import Phase, Posture
from hoap3_walk.gait.odometry import OdometryEstimate
from hoap3_walk.gait.parameters import RANGES, GaitParameters
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.gait.runner import BalanceMode, StateReport
from hoap3_walk.live.goal import FollowerReport, GoalReport, GoalState, PlannerReport
from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS
from hoap3_walk.planning import world
from hoap3_walk.planning.geometry import polygon_problem
from hoap3_walk.realtime import datalog
from hoap3_walk_msgs.msg import (
    DataLog,
    FootPressure,
    FootstepArray,
    GaitAdjustment,
    GaitParameterClip,
    GaitState,
    GoalStatus,
    Obstacle,
    ObstacleArray,
    PathFollowerStatus,
    PlannerStatus,
    PostureTarget,
)
from hoap3_walk_msgs.msg import Footstep as FootstepMsg
from hoap3_walk_msgs.msg import GaitParameters as GaitParametersMsg
from hoap3_walk_msgs.msg import VelocityEnvelope as VelocityEnvelopeMsg

STILL = EnvelopeResult(Velocity(0.0, 0.0, 0.0), Velocity(0.0, 0.0, 0.0), 1.0, Limit.NONE)
TILT_TOLERANCE = 1e-3  # rad: a sole pose tilted more than this is not lying on the floor

SIDES: dict[str, int] = {"l": FootstepMsg.LEFT, "r": FootstepMsg.RIGHT}
PHASES: dict[Phase, int] = {
    Phase.STANDING: GaitState.PHASE_STANDING,
    Phase.START: GaitState.PHASE_START,
    Phase.TRANSFER: GaitState.PHASE_TRANSFER,
    Phase.SWING: GaitState.PHASE_SWING,
    Phase.RETURN: GaitState.PHASE_RETURN,
}
PHASE_NAMES: dict[int, str] = {value: phase.value for phase, value in PHASES.items()} | {
    GaitState.PHASE_FALLEN: "fallen"
}
"""The core's phase names by GaitState value, plus "fallen" (the names gait/state used as text)."""
SUPPORTS: dict[str, int] = {"l": GaitState.SUPPORT_LEFT, "r": GaitState.SUPPORT_RIGHT, "both": GaitState.SUPPORT_BOTH}
ADJUSTMENTS: dict[str, int] = {
    "rotation": GaitAdjustment.ROTATION,
    "away_from_body": GaitAdjustment.AWAY_FROM_BODY,
    "lift": GaitAdjustment.LIFT,
    "hold": GaitAdjustment.HOLD,
}
BALANCE_MODES: dict[BalanceMode, int] = {
    BalanceMode.CLOSED_LOOP: GaitState.BALANCE_CLOSED_LOOP,
    BalanceMode.OPEN_NO_CONTROLLER: GaitState.BALANCE_OPEN_NO_CONTROLLER,
    BalanceMode.OPEN_LATE: GaitState.BALANCE_OPEN_LATE,
}
LIMITS: dict[Limit, int] = {
    Limit.NONE: GaitState.LIMIT_NONE,
    Limit.FORWARD: GaitState.LIMIT_FORWARD,
    Limit.BACKWARD: GaitState.LIMIT_BACKWARD,
    Limit.LATERAL: GaitState.LIMIT_LATERAL,
    Limit.TURN: GaitState.LIMIT_TURN,
    Limit.COMBINED: GaitState.LIMIT_COMBINED,
}
FOLLOW_STATES: dict[FollowState, int] = {
    FollowState.IDLE: PathFollowerStatus.STATE_IDLE,
    FollowState.WALKING: PathFollowerStatus.STATE_WALKING,
    FollowState.REACHED: PathFollowerStatus.STATE_REACHED,
    FollowState.FAILED: PathFollowerStatus.STATE_FAILED,
}
FSR_SITES = ("front_outer", "front_inner", "back_outer", "back_inner")
"""FootPressure's index constants by name: FootPressure.FRONT_OUTER is FSR_SITES.index("front_outer")."""


# --- times, poses ---------------------------------------------------------------------------------------------


def time_msg(seconds: float) -> Time:
    """builtin_interfaces/Time of a time (s, finite, >= 0)."""
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"a time must be finite and not negative, got {seconds}")
    nanoseconds = round(seconds * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds_of(stamp: Time | Duration) -> float:
    """Seconds (s) of a builtin_interfaces/Time or Duration."""
    return stamp.sec + stamp.nanosec * 1e-9


def duration_msg(seconds: float) -> Duration:
    """builtin_interfaces/Duration of a length of time (s, finite, >= 0)."""
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"a duration must be finite and not negative, got {seconds}")
    nanoseconds = round(seconds * 1e9)
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def floor_pose(pose: Pose2D) -> Pose:
    """geometry_msgs/Pose of a pose on the floor: z = 0, a rotation about z by the heading."""
    half = pose.yaw / 2.0
    return Pose(
        position=Point(x=float(pose.x), y=float(pose.y), z=0.0),
        orientation=Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half)),
    )


def floor_pose_of(pose: Pose, what: str = "pose") -> Pose2D:
    """The pose on the floor (x, y, heading) of a flat geometry_msgs/Pose; ValueError if it is not one.

    The numbers must be finite, the quaternion not zero (it is normalised) and its z axis vertical within
    TILT_TOLERANCE: a sole lies flat. The height (position.z) is not used.
    """
    p, q = pose.position, pose.orientation
    numbers = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in numbers):
        raise ValueError(f"{what} has a NaN or infinite number")
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if norm < 1e-9:
        raise ValueError(f"{what} has a zero quaternion")
    x, y, z, w = q.x / norm, q.y / norm, q.z / norm, q.w / norm
    tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
    if tilt > TILT_TOLERANCE:
        raise ValueError(f"{what} is tilted by {math.degrees(tilt):.2f} deg: a sole lies flat on the floor")
    return Pose2D(float(p.x), float(p.y), math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def floor_point(xy: Sequence[float] | np.ndarray) -> Point:
    """geometry_msgs/Point on the floor (z = 0) of an x, y pair (m)."""
    return Point(x=float(xy[0]), y=float(xy[1]), z=0.0)


# --- footsteps ------------------------------------------------------------------------------------------------


def footstep_msg(step: Footstep | None) -> FootstepMsg:
    """hoap3_walk_msgs/Footstep of a core footstep; side NONE for None (no footstep)."""
    if step is None:
        return FootstepMsg(side=FootstepMsg.NONE)
    return FootstepMsg(side=SIDES[step.side], pose=floor_pose(step.pose))


def footstep_of(msg: FootstepMsg, what: str = "footstep") -> Footstep | None:
    """The core footstep of a message; None for side NONE; ValueError for another side or a bad pose."""
    if msg.side == FootstepMsg.NONE:
        return None
    side = {value: name for name, value in SIDES.items()}.get(msg.side)
    if side is None:
        raise ValueError(f"{what} has side {msg.side}, not LEFT ({FootstepMsg.LEFT}) or RIGHT ({FootstepMsg.RIGHT})")
    return Footstep(side, floor_pose_of(msg.pose, what))


def footstep_array(steps: Iterable[Footstep], frame_id: str, time: float) -> FootstepArray:
    """hoap3_walk_msgs/FootstepArray of footsteps in `frame_id`, stamped `time` (s); empty: stop."""
    msg = FootstepArray(footsteps=[footstep_msg(step) for step in steps])
    msg.header.frame_id, msg.header.stamp = frame_id, time_msg(time)
    return msg


def footsteps_of(msg: FootstepArray, frame_id: str | None = None) -> list[Footstep]:
    """The footsteps of an array, in order; ValueError (the whole array refused) for any bad one.

    With `frame_id`, the array must be in that frame. A footstep of side NONE is refused: it is not a
    footstep to take.
    """
    if frame_id is not None and msg.header.frame_id != frame_id:
        raise ValueError(f"footsteps are in {msg.header.frame_id!r}, not {frame_id!r}")
    steps = []
    for i, item in enumerate(msg.footsteps):
        step = footstep_of(item, f"footstep {i}")
        if step is None:
            raise ValueError(f"footstep {i} has side NONE: LEFT or RIGHT is needed")
        steps.append(step)
    return steps


# --- gait parameters and state --------------------------------------------------------------------------------


def gait_parameters_msg(params: GaitParameters) -> GaitParametersMsg:
    """hoap3_walk_msgs/GaitParameters of the core's parameters."""
    return GaitParametersMsg(**{name: float(getattr(params, name)) for name in RANGES})


def gait_parameters_of(msg: GaitParametersMsg) -> GaitParameters:
    """The core's parameters of a message; ValueError if one is not finite (ranges are the generator's clip)."""
    values = {name: float(getattr(msg, name)) for name in RANGES}
    bad = [name for name, value in values.items() if not math.isfinite(value)]
    if bad:
        raise ValueError(f"gait parameters {', '.join(bad)} are not finite")
    return GaitParameters(**values)


def twist_msg(velocity: Velocity) -> Twist:
    """geometry_msgs/Twist of a planar velocity: linear.x, linear.y (m/s), angular.z (rad/s)."""
    twist = Twist()
    twist.linear.x, twist.linear.y, twist.angular.z = float(velocity.vx), float(velocity.vy), float(velocity.wz)
    return twist


def velocity_of(twist: Twist, what: str = "twist") -> Velocity:
    """The planar velocity of a geometry_msgs/Twist; ValueError for a NaN or infinite number in it."""
    numbers = (twist.linear.x, twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y, twist.angular.z)
    if not all(math.isfinite(v) for v in numbers):
        raise ValueError(f"{what} has a NaN or infinite number")
    return Velocity(float(twist.linear.x), float(twist.linear.y), float(twist.angular.z))


def set_velocity_command(msg: GaitState, command: EnvelopeResult) -> GaitState:
    """Fill GaitState's velocity fields from the runner's command (what was asked, what is walked, why)."""
    msg.velocity_requested, msg.velocity_walked = twist_msg(command.requested), twist_msg(command.applied)
    msg.velocity_scale, msg.velocity_limit = float(command.scale), LIMITS[command.limit]
    return msg


def velocity_command_of(msg: GaitState) -> EnvelopeResult:
    """The velocity command a GaitState reports; ValueError for a bad number, scale or limit value."""
    limits = {value: limit for limit, value in LIMITS.items()}
    if msg.velocity_limit not in limits:
        raise ValueError(f"gait state velocity_limit {msg.velocity_limit} is not a GaitState LIMIT_* value")
    if not math.isfinite(msg.velocity_scale) or not 0.0 < msg.velocity_scale <= 1.0:
        raise ValueError(f"gait state velocity_scale {msg.velocity_scale} is not in (0, 1]")
    return EnvelopeResult(
        velocity_of(msg.velocity_requested, "velocity_requested"),
        velocity_of(msg.velocity_walked, "velocity_walked"),
        float(msg.velocity_scale),
        limits[msg.velocity_limit],
    )


def gait_state_msg(
    posture: Posture,
    *,
    time: float,
    frame_id: str,
    steps_taken: int,
    parameters: GaitParameters,
    balance: int = GaitState.BALANCE_CLOSED_LOOP,
    late_offsets_dropped: int = 0,
    refused: Sequence[str] = (),
    command: EnvelopeResult | None = None,
) -> GaitState:
    """hoap3_walk_msgs/GaitState of one posture of the generator, reached at `time` (s, simulated).

    `frame_id` is the generator's world frame (that of the posture's soles, CoM and ZMP reference);
    `balance` one of GaitState's BALANCE_* values; `refused` the inputs refused since the last state;
    `command` the velocity command and what is walked of it (None: none, zero).
    """
    if balance not in (
        GaitState.BALANCE_CLOSED_LOOP,
        GaitState.BALANCE_OPEN_NO_CONTROLLER,
        GaitState.BALANCE_OPEN_LATE,
    ):
        raise ValueError(f"balance {balance} is not a GaitState BALANCE_* value")
    msg = GaitState(
        phase=PHASES[posture.phase],
        phase_progress=float(posture.progress),
        support=SUPPORTS[posture.support],
        left_sole=floor_pose(posture.feet["l"]),
        right_sole=floor_pose(posture.feet["r"]),
        com=Point(x=float(posture.com[0]), y=float(posture.com[1]), z=float(posture.com[2])),
        com_target=floor_point(posture.com_target),
        com_iterations=int(posture.com_iterations),
        planned=footstep_msg(posture.planned),
        landed=footstep_msg(posture.landed),
        steps_taken=int(steps_taken),
        balance=balance,
        late_offsets_dropped=int(late_offsets_dropped),
        parameters=gait_parameters_msg(parameters),
        ik_failed=bool(posture.ik_failed),
        refused=list(refused),
    )
    msg.header.frame_id, msg.header.stamp = frame_id, time_msg(time)
    if posture.zmp_reference is not None:
        msg.has_zmp_reference, msg.zmp_reference = True, floor_point(posture.zmp_reference)
    msg.clips = [
        GaitParameterClip(parameter=c.parameter, asked=float(c.asked), given=float(c.given), reason=c.reason)
        for c in posture.clips
    ]
    msg.adjustments = [
        GaitAdjustment(kind=ADJUSTMENTS[a.kind], amount=float(a.amount), reason=a.reason) for a in posture.adjustments
    ]
    return set_velocity_command(msg, command or STILL)


def fallen_gait_state(*, time: float, frame_id: str, steps_taken: int, reason: str) -> GaitState:
    """hoap3_walk_msgs/GaitState of a fallen robot: PHASE_FALLEN, no support, no reference, and why."""
    msg = GaitState(
        phase=GaitState.PHASE_FALLEN, support=GaitState.SUPPORT_NONE, steps_taken=int(steps_taken), fall_reason=reason
    )
    msg.header.frame_id, msg.header.stamp = frame_id, time_msg(time)
    return set_velocity_command(msg, STILL)


def gait_state_of_report(report: StateReport, parameters: GaitParameters, frame_id: str) -> GaitState:
    """hoap3_walk_msgs/GaitState of the gait runner's report (`hoap3_walk.gait.runner.StateReport`).

    `parameters` are the generator's in effect, `frame_id` its world frame; a report without a posture
    is the fallen state.
    """
    if report.posture is None:
        return fallen_gait_state(
            time=report.stamp, frame_id=frame_id, steps_taken=report.steps_taken, reason=report.fall_reason
        )
    return gait_state_msg(
        report.posture,
        time=report.stamp,
        frame_id=frame_id,
        steps_taken=report.steps_taken,
        parameters=parameters,
        balance=BALANCE_MODES[report.balance],
        late_offsets_dropped=report.late_offsets,
        refused=report.refused,
        command=report.command,
    )


# --- the velocity envelope, the walk odometry -----------------------------------------------------------------


def velocity_envelope_msg(envelope: VelocityEnvelope, time: float, frame_id: str = "base_link") -> VelocityEnvelopeMsg:
    """hoap3_walk_msgs/VelocityEnvelope of the gait's envelope, made for simulated time `time` (s)."""
    msg = VelocityEnvelopeMsg(
        step_duration=float(envelope.step_duration),
        forward=float(envelope.forward),
        backward=float(envelope.backward),
        lateral=float(envelope.lateral),
        turn=float(envelope.turn),
        sideways_turning_fractions=[float(f) for f in SIDEWAYS_FRACTIONS] if envelope.sideways_turning else [],
        sideways_turning_reach=[float(r) for r in envelope.sideways_turning],
    )
    msg.header.frame_id, msg.header.stamp = frame_id, time_msg(time)
    return msg


def velocity_envelope_of(msg: VelocityEnvelopeMsg) -> VelocityEnvelope:
    """The envelope a VelocityEnvelope message carries; ValueError if it is not one.

    Refused: a maximum or step duration that is not positive and finite, fractions other than the gait's
    (`gait.envelope.SIDEWAYS_FRACTIONS`), not one reach per fraction, a reach outside (0, 1].
    """
    fractions = [float(f) for f in msg.sideways_turning_fractions]
    reach = [float(r) for r in msg.sideways_turning_reach]
    if len(fractions) != len(reach):
        raise ValueError(f"velocity envelope has {len(fractions)} fractions but {len(reach)} reaches")
    if fractions and (
        len(fractions) != len(SIDEWAYS_FRACTIONS) or not np.allclose(fractions, SIDEWAYS_FRACTIONS, rtol=0.0, atol=1e-9)
    ):
        raise ValueError(f"velocity envelope fractions {fractions} are not the gait's {list(SIDEWAYS_FRACTIONS)}")
    if any(not math.isfinite(r) or not 0.0 < r <= 1.0 for r in reach):
        raise ValueError(f"velocity envelope reaches {reach} must lie in (0, 1]")
    return VelocityEnvelope(
        float(msg.step_duration),
        forward=float(msg.forward),
        backward=float(msg.backward),
        lateral=float(msg.lateral),
        turn=float(msg.turn),
        sideways_turning=tuple(reach),
    )


def odometry_msg(
    estimate: OdometryEstimate, frame_id: str = "odom", child_frame_id: str = "base_footprint"
) -> Odometry:
    """nav_msgs/Odometry of the walk odometry: base_footprint's pose in `frame_id` and its twist in its own axes.

    Stamped with the estimate's simulated time; the covariances are the estimate's 6x6 (row-major, x, y,
    z, roll, pitch, yaw).
    """
    msg = Odometry(child_frame_id=child_frame_id)
    msg.header.frame_id, msg.header.stamp = frame_id, time_msg(estimate.time)
    msg.pose.pose = floor_pose(estimate.footprint)
    msg.pose.covariance = [float(v) for v in np.asarray(estimate.pose_covariance, dtype=float).reshape(36)]
    vx, vy, wz = estimate.twist
    msg.twist.twist = twist_msg(Velocity(vx, vy, wz))
    msg.twist.covariance = [float(v) for v in np.asarray(estimate.twist_covariance, dtype=float).reshape(36)]
    return msg


def phase_name(msg: GaitState) -> str:
    """The phase's name ("standing", "start", "transfer", "swing", "return" or "fallen"); ValueError if unknown."""
    if msg.phase not in PHASE_NAMES:
        raise ValueError(f"gait state phase {msg.phase} is not a GaitState PHASE_* value")
    return PHASE_NAMES[msg.phase]


@dataclass(frozen=True)
class GaitReference:
    """What the balance controller needs of a gait state: its CoP reference and where the feet are."""

    time: float  # s (simulated): when the posture is reached
    zmp: np.ndarray  # (2,) m, x y in the generator's frame: where the CoP should be
    support: str | None  # "l" or "r" in single support, None in double support
    soles: dict[str, Pose2D]  # "l" and "r": the generator's soles on the floor


def gait_reference_of(msg: GaitState) -> GaitReference | None:
    """The balance reference of a gait state; None when it has none (fallen); ValueError if it is malformed."""
    name = phase_name(msg)
    if not msg.has_zmp_reference:
        return None
    support = {GaitState.SUPPORT_LEFT: "l", GaitState.SUPPORT_RIGHT: "r", GaitState.SUPPORT_BOTH: None}
    if msg.support not in support:
        raise ValueError(f"gait state ({name}) has support {msg.support}, not LEFT, RIGHT or BOTH")
    zmp = np.array([msg.zmp_reference.x, msg.zmp_reference.y], dtype=float)
    if not np.all(np.isfinite(zmp)):
        raise ValueError("gait state's zmp_reference is not finite")
    soles = {"l": floor_pose_of(msg.left_sole, "left_sole"), "r": floor_pose_of(msg.right_sole, "right_sole")}
    return GaitReference(seconds_of(msg.header.stamp), zmp, support[msg.support], soles)


def landed_of(msg: GaitState) -> Footstep | None:
    """The footstep that landed at this gait state, or None; ValueError if it is malformed."""
    return footstep_of(msg.landed, "landed footstep")


def planned_of(msg: GaitState) -> Footstep | None:
    """The footstep being taken (swing), or None; ValueError if it is malformed."""
    return footstep_of(msg.planned, "planned footstep")


# --- the real-time module -------------------------------------------------------------------------------------


def posture_target_msg(
    names: Sequence[str],
    positions: Sequence[float] | np.ndarray,
    *,
    start: float | None = None,
    duration: float | None = None,
    step_size: float | None = None,
) -> PostureTarget:
    """hoap3_walk_msgs/PostureTarget: joint angles (rad) by name, the move's start (s) and its speed.

    At most one of `duration` (s) and `step_size` (pulses per tick); None: not given.
    """
    if duration is not None and step_size is not None:
        raise ValueError("give the move's duration or its step size, not both")
    msg = PostureTarget(joint_names=list(names), positions=[float(v) for v in positions])
    if start is not None:
        msg.header.stamp = time_msg(start)
    if duration is not None:
        msg.duration = duration_msg(duration)
    if step_size is not None:
        msg.step_size = float(step_size)
    return msg


def joint_names_problem(names: Sequence[str]) -> str | None:
    """Why a list of joint names is not the 21 HOAP-3 joints each once, or None."""
    names = list(names)
    if len(names) == NUM_JOINTS and set(names) == set(JOINT_NAMES):
        return None
    missing = [n for n in JOINT_NAMES if n not in names]
    unknown = sorted({n for n in names if n not in JOINT_NAMES})
    repeated = sorted({n for n in names if names.count(n) > 1})
    parts = [f"{len(names)} names"]
    parts += [f"missing {missing}"] if missing else []
    parts += [f"unknown {unknown}"] if unknown else []
    parts += [f"repeated {repeated}"] if repeated else []
    return f"joint_names must be the {NUM_JOINTS} HOAP-3 joints each once: " + ", ".join(parts)


def joint_angles_of(msg: Any) -> np.ndarray:
    """The 21 measured angles (rad) in device order of a sensor_msgs/JointState.

    ValueError when the names are not the 21 joints each once, the positions are not one per name, or
    one is NaN or infinite.
    """
    problem = joint_names_problem(msg.name)
    if problem:
        raise ValueError(problem)
    if len(msg.position) != NUM_JOINTS:
        raise ValueError(f"{len(msg.position)} positions for {NUM_JOINTS} names")
    names = list(msg.name)
    angles = np.asarray(msg.position, dtype=float)[[names.index(n) for n in JOINT_NAMES]]
    if not np.all(np.isfinite(angles)):
        raise ValueError("NaN or infinite positions")
    return angles


def joint_positions_of(msg: Any) -> dict[str, float] | None:
    """The positions (rad) by joint name of a sensor_msgs/JointState; None when names and positions do not pair up.

    The values are not checked (the gait runner ignores a measurement with a NaN or infinite one).
    """
    if len(msg.name) != len(msg.position):
        return None
    return dict(zip(msg.name, msg.position, strict=True))


def imu_of(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """(accelerometer (m/s^2), gyro (rad/s)) of a sensor_msgs/Imu; ValueError for a NaN or infinite value."""
    a, w = msg.linear_acceleration, msg.angular_velocity
    accel, gyro = np.array([a.x, a.y, a.z]), np.array([w.x, w.y, w.z])
    if not (np.all(np.isfinite(accel)) and np.all(np.isfinite(gyro))):
        raise ValueError("NaN or infinite values")
    return accel, gyro


def joint_commands_of(msg: Any) -> tuple[list[np.ndarray], float | None]:
    """(per-tick postures in device order (rad), planned time of the first (s) or None) of a JointTrajectory.

    ValueError when the joint names are not the 21 joints each once. A point of another length is passed
    on as it is: the command buffer refuses the batch with its own reason.
    """
    problem = joint_names_problem(msg.joint_names)
    if problem:
        raise ValueError(problem)
    names = list(msg.joint_names)
    order = [names.index(n) for n in JOINT_NAMES]
    postures = [np.asarray(point.positions, dtype=float) for point in msg.points]
    start = seconds_of(msg.header.stamp)  # 0: right after what is buffered
    return [p[order] if p.shape == (NUM_JOINTS,) else p for p in postures], (start if start > 0 else None)


def posture_target_of(msg: PostureTarget) -> tuple[np.ndarray, float | None, float | None, float | None]:
    """(angles in device order (rad), step size (pulses/tick) or None, duration (s) or None, start (s) or None).

    ValueError for a malformed message: not the 21 joints each once, positions of another length, both a
    duration and a step size, a negative duration, a step size that is not finite or negative. The values'
    ranges and the joint limits are the posture queue's to check.
    """
    problem = joint_names_problem(msg.joint_names)
    if problem:
        raise ValueError(problem)
    values = np.asarray(msg.positions, dtype=float)
    if values.shape != (NUM_JOINTS,):
        raise ValueError(f"{values.size} positions for {NUM_JOINTS} joint names")
    names = list(msg.joint_names)
    angles = values[[names.index(n) for n in JOINT_NAMES]]
    duration = seconds_of(msg.duration)
    if duration < 0:
        raise ValueError(f"duration {duration} s is negative")
    if not math.isfinite(msg.step_size) or msg.step_size < 0:
        raise ValueError(f"step_size {msg.step_size} is not finite and positive (zero: not given)")
    if duration > 0 and msg.step_size > 0:
        raise ValueError("duration and step_size are both given: at most one says how fast to move")
    start = seconds_of(msg.header.stamp)
    return (
        angles,
        float(msg.step_size) if msg.step_size > 0 else None,
        duration if duration > 0 else None,
        start if start > 0 else None,
    )


def foot_pressure_msg(forces: Sequence[float] | np.ndarray, time: float) -> FootPressure:
    """hoap3_walk_msgs/FootPressure of the eight FSR forces (N, in `hoap3_walk.balance.cop.FSR_ORDER`)."""
    values = np.asarray(forces, dtype=float)
    if values.shape != (len(FSR_ORDER),):
        raise ValueError(f"{values.size} forces, not {len(FSR_ORDER)}")
    msg = FootPressure(left=values[:4].copy(), right=values[4:].copy())
    msg.header.stamp = time_msg(time)
    return msg


def foot_pressure_of(msg: FootPressure) -> np.ndarray:
    """The eight FSR forces (N) in `FSR_ORDER` (left then right); ValueError if one is not finite."""
    forces = np.concatenate([np.asarray(msg.left, dtype=float), np.asarray(msg.right, dtype=float)])
    if not np.all(np.isfinite(forces)):
        raise ValueError("foot pressure has a NaN or infinite force")
    return forces


def data_log_msg(record: np.ndarray) -> DataLog:
    """hoap3_walk_msgs/DataLog of a data log record (`hoap3_walk.realtime.datalog`); NaN sensors stay NaN."""
    fields = datalog.parse_record(np.asarray(record, dtype=float))
    imu = {
        name: Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))
        for name, v in (
            ("accel", np.asarray(fields["accel"], dtype=float)),
            ("gyro", np.asarray(fields["gyro"], dtype=float)),
        )
    }
    fsr = np.asarray(fields["fsr"], dtype=float)
    msg = DataLog(
        start_time=time_msg(float(fields["start_time"])),
        sequence=_count(float(fields["sequence"]), "sequence"),
        steps=_count(float(fields["steps"]), "steps"),
        step_size=float(fields["step_size"]),
        left_fsr=fsr[:4].copy(),
        right_fsr=fsr[4:].copy(),
        linear_acceleration=imu["accel"],
        angular_velocity=imu["gyro"],
        encoder=np.asarray(fields["encoder"], dtype=float),
        command=np.asarray(fields["command"], dtype=float),
    )
    msg.header.stamp = time_msg(float(fields["time"]))
    return msg


def data_log_record(msg: DataLog) -> np.ndarray:
    """The data log record (`hoap3_walk.realtime.datalog` layout) of a DataLog message."""
    a, g = msg.linear_acceleration, msg.angular_velocity
    return datalog.make_record(
        time=seconds_of(msg.header.stamp),
        start_time=seconds_of(msg.start_time),
        sequence=msg.sequence,
        steps=msg.steps,
        step_size=msg.step_size,
        fsr=np.concatenate([msg.left_fsr, msg.right_fsr]),
        accel=[a.x, a.y, a.z],
        gyro=[g.x, g.y, g.z],
        encoder=msg.encoder,
        command=msg.command,
    )


def _count(value: float, name: str) -> int:
    if not math.isfinite(value) or value < 0 or value != int(value):
        raise ValueError(f"data log {name} {value} is not a count")
    return int(value)


# --- tracked obstacles ----------------------------------------------------------------------------------------


def obstacle_array(obstacles: Iterable[world.Obstacle], frame_id: str, time: float) -> ObstacleArray:
    """hoap3_walk_msgs/ObstacleArray of the world's obstacles: each one's footprint polygon (float32) and height."""
    msg = ObstacleArray()
    msg.header.frame_id, msg.header.stamp = frame_id, time_msg(time)
    for obstacle in obstacles:
        corners = obstacle.footprint().astype(np.float32)  # Point32: what is sent is what the message holds
        footprint = Polygon(points=[Point32(x=float(x), y=float(y), z=0.0) for x, y in corners])
        msg.obstacles.append(Obstacle(name=obstacle.name, footprint=footprint, height=float(obstacle.height)))
    return msg


def obstacles_of(msg: ObstacleArray, frame_id: str | None = None) -> list[world.Obstacle]:
    """The obstacles of an array, as polygon obstacles; ValueError (the whole array refused) for a bad one.

    With `frame_id`, the array must be in that frame. Each footprint must be a simple polygon
    (`hoap3_walk.planning.geometry.polygon_problem`) and each height finite and positive.
    """
    if frame_id is not None and msg.header.frame_id != frame_id:
        raise ValueError(f"obstacles are in {msg.header.frame_id!r}, not {frame_id!r}")
    found = []
    for i, item in enumerate(msg.obstacles):
        vertices = np.array([[p.x, p.y] for p in item.footprint.points], dtype=float).reshape(-1, 2)
        problem = polygon_problem(vertices)
        if problem:
            raise ValueError(f"obstacle {i} ({item.name!r}): its footprint {problem}")
        if not math.isfinite(item.height) or item.height <= 0:
            raise ValueError(f"obstacle {i} ({item.name!r}): height {item.height} is not positive")
        found.append(
            world.Obstacle(
                "polygon", item.name, vertices=tuple(map(tuple, vertices.tolist())), height=float(item.height)
            )
        )
    return found


# --- path follower, tf ----------------------------------------------------------------------------------------


def follower_status_of_report(report: StatusReport) -> PathFollowerStatus:
    """hoap3_walk_msgs/PathFollowerStatus of the follow runner's status report."""
    return follower_status_msg(
        report.status,
        time=report.time,
        path_length=report.path_length,
        in_flight=report.in_flight,
        refused=report.refused,
    )


def plan_poses_of(msg: Any) -> list[PlanPose]:
    """The poses of a nav_msgs/Path as the follow runner takes them (checked there: frames, numbers)."""
    return [
        PlanPose(
            s.header.frame_id,
            (s.pose.position.x, s.pose.position.y, s.pose.position.z),
            (s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w),
        )
        for s in msg.poses
    ]


def follower_status_msg(
    status: FollowStatus, *, time: float, path_length: float, in_flight: int, refused: Sequence[str] = ()
) -> PathFollowerStatus:
    """hoap3_walk_msgs/PathFollowerStatus of the follower's status at `time` (s), measured in `map`."""
    msg = PathFollowerStatus(
        state=FOLLOW_STATES[status.state],
        reason=status.reason,
        path_length=float(path_length),
        progress=float(status.progress),
        remaining=float(status.remaining),
        cross_track=float(status.cross_track),
        heading_error=float(status.heading_error),
        goal_distance=float(status.goal_distance),
        steps_landed=int(status.steps_landed),
        steps_planned=int(status.steps_planned),
        in_flight=int(in_flight),
        refused=list(refused),
    )
    msg.header.frame_id, msg.header.stamp = "map", time_msg(time)
    return msg


def follow_state_of(msg: PathFollowerStatus) -> FollowState:
    """The follower's state of a status message; ValueError for an unknown value."""
    for state, value in FOLLOW_STATES.items():
        if value == msg.state:
            return state
    raise ValueError(f"path follower state {msg.state} is not a PathFollowerStatus STATE_* value")


def follower_report_of(msg: PathFollowerStatus) -> FollowerReport:
    """What goal_server reads of path_follower's status; ValueError for an unknown state."""
    return FollowerReport(
        follow_state_of(msg).value,
        msg.reason,
        float(msg.path_length),
        float(msg.remaining),
        float(msg.goal_distance),
        float(msg.heading_error),
        int(msg.steps_landed),
        tuple(msg.refused),
    )


# --- planner, goals -------------------------------------------------------------------------------------------

GOAL_STATES: dict[GoalState, int] = {
    GoalState.IDLE: GoalStatus.STATE_IDLE,
    GoalState.PLANNING: GoalStatus.STATE_PLANNING,
    GoalState.WALKING: GoalStatus.STATE_WALKING,
    GoalState.REACHED: GoalStatus.STATE_REACHED,
    GoalState.FAILED: GoalStatus.STATE_FAILED,
    GoalState.REFUSED: GoalStatus.STATE_REFUSED,
    GoalState.REPLACED: GoalStatus.STATE_REPLACED,
}


def planner_status_msg(
    result, start: Sequence[float], goal: Sequence[float], clearance: float, time: float
) -> PlannerStatus:
    """hoap3_walk_msgs/PlannerStatus of one plan_path request planned at `time` (s).

    Start, goal and clearance (m) as asked; `result` (a planning.planner.PlanResult) as found.
    """
    msg = PlannerStatus(
        start=floor_point(start),
        goal=floor_point(goal),
        clearance=float(clearance),
        ok=bool(result.ok),
        failure=str(result.reason.value),
        points=len(result.path) if result.ok else 0,
        length=float(result.length) if result.ok else math.nan,
        path_clearance=float(result.clearance) if result.ok else math.nan,
    )
    if result.ok:
        msg.message = f"path of {len(result.path)} points, {result.length:.3f} m, clearance {result.clearance:.3f} m"
    else:
        msg.message = result.message
    msg.header.frame_id, msg.header.stamp = "map", time_msg(time)
    return msg


def planner_report_of(msg: PlannerStatus) -> PlannerReport:
    """What goal_server reads of the planner's status; ValueError for a non-finite start or goal."""
    start, goal = (float(msg.start.x), float(msg.start.y)), (float(msg.goal.x), float(msg.goal.y))
    if not all(math.isfinite(v) for v in (*start, *goal)):
        raise ValueError(f"planner status of a request from {start} to {goal}: not finite")
    return PlannerReport(start, goal, bool(msg.ok), msg.failure, msg.message)


def goal_status_msg(report: GoalReport, time: float) -> GoalStatus:
    """hoap3_walk_msgs/GoalStatus of a goal_server report at `time` (s).

    Its goal is the goal as it came when the report's token is a geometry_msgs/PoseStamped.
    """
    msg = GoalStatus(
        goal_id=int(report.goal_id),
        state=GOAL_STATES[report.state],
        reason=report.reason,
        planner_reason=report.planner_reason,
        path_length=float(report.path_length),
        remaining=float(report.remaining),
        distance=float(report.distance),
        heading_error=float(report.heading_error),
        steps_landed=int(report.steps_landed),
    )
    if isinstance(report.token, PoseStamped):
        msg.goal = report.token
    msg.header.frame_id, msg.header.stamp = "map", time_msg(time)
    return msg


def tf_message(transforms: Iterable[Transform]) -> TFMessage:
    """tf2_msgs/TFMessage of the recorder's transforms (`hoap3_walk.bag.tf.Transform`), for a live `/tf`."""
    msg = TFMessage()
    for t in transforms:
        item = TransformStamped(child_frame_id=t.child)
        item.header.frame_id = t.parent
        item.header.stamp = Time(sec=t.stamp[0], nanosec=t.stamp[1])
        item.transform.translation = Vector3(
            x=float(t.translation[0]), y=float(t.translation[1]), z=float(t.translation[2])
        )
        x, y, z, w = t.rotation
        item.transform.rotation = Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))
        msg.transforms.append(item)
    return msg
