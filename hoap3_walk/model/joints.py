"""The HOAP-3 joint table: the 21 DC-motor joints in motor-board device order, limits, encoder signs.

Device order is the manual's (MAN 7.2): 1-6 right leg (hip yaw, roll, pitch, knee, ankle pitch, ankle
roll), 7-10 right arm (shoulder pitch, roll, yaw, elbow), 11-16 left leg, 17-20 left arm, 21 waist.
Every array of joint values in this package (commands, postures, encoders) uses this order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hoap3_walk.model.urdf import load_urdf

PULSES_PER_DEGREE = 209.0  # MAN 6.3: incremental encoders, 209 pulses per degree

LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
JOINT_NAMES: tuple[str, ...] = (
    *(f"r_{j}" for j in LEG),
    *(f"r_{j}" for j in ARM),
    *(f"l_{j}" for j in LEG),
    *(f"l_{j}" for j in ARM),
    "waist",
)
NUM_JOINTS = len(JOINT_NAMES)
LEG_INDICES = {"r": list(range(0, 6)), "l": list(range(10, 16))}

# Encoder sign per joint (MAN: "sign +/-, set per joint"; the per-joint table is not in the public
# sources). EST: the motors are mounted mirrored, so roll and yaw count the other way on the right side.
ENCODER_SIGNS = np.array([-1.0 if n.startswith("r_") and ("roll" in n or "yaw" in n) else 1.0 for n in JOINT_NAMES])


@dataclass(frozen=True)
class Joint:
    """One DC-motor joint: device id (1-based), limits (rad), effort (N*m) and velocity (rad/s) limits."""

    name: str
    device_id: int
    lower: float
    upper: float
    effort: float
    velocity: float
    encoder_sign: float


def joint_table(urdf_path: str | Path) -> list[Joint]:
    """The 21 joints in device order with the limits of the URDF at `urdf_path`."""
    joints = {j.name: j for j in load_urdf(urdf_path).joints}
    missing = [n for n in JOINT_NAMES if n not in joints]
    if missing:
        raise ValueError(f"{urdf_path}: missing joints {missing}")
    return [
        Joint(n, i + 1, joints[n].lower, joints[n].upper, joints[n].effort, joints[n].velocity, float(ENCODER_SIGNS[i]))
        for i, n in enumerate(JOINT_NAMES)
    ]


def joint_limits(urdf_path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The lower and upper limits (rad) of the 21 joints in device order, from the URDF at `urdf_path`."""
    joints = joint_table(urdf_path)
    return np.array([j.lower for j in joints]), np.array([j.upper for j in joints])


def angles_to_encoder(angles: np.ndarray) -> np.ndarray:
    """Joint angles (rad, device order) to encoder counts (pulses, rounded to whole pulses)."""
    return np.rint(np.asarray(angles, dtype=float) * (180.0 / math.pi) * PULSES_PER_DEGREE * ENCODER_SIGNS)


def encoder_to_angles(counts: np.ndarray) -> np.ndarray:
    """Encoder counts (pulses, device order) to joint angles (rad)."""
    return np.asarray(counts, dtype=float) * ENCODER_SIGNS / PULSES_PER_DEGREE * (math.pi / 180.0)


def quantize(angles: np.ndarray) -> np.ndarray:
    """Joint angles (rad) rounded to the encoder resolution of 1/209 degree."""
    return encoder_to_angles(angles_to_encoder(angles))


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
