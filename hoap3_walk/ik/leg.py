"""Closed-form inverse kinematics of one 6-DOF HOAP-3 leg, per call and vectorized over many targets.

The leg (see `geometry`) is hip yaw, roll and pitch about one point, a knee, and ankle pitch and roll
about one point. Given the sole pose T in base_link the solution follows from geometry alone, with no
iteration (the usual decoupling at the ankle, as in Kajita et al., "Introduction to Humanoid Robotics", ch. 2):

1. ankle centre  a = p + R (0, 0, sole); the hip seen from the foot  v = Rᵀ (hip − a), |v| = D;
2. knee from D by the law of cosines, written with the half-angle tangent so that it stays exact at
   the straight knee: knee = 2 atan2(√((L1+L2)² − D²), √(D² − (L1−L2)²));
3. ankle roll = atan2(v_y, v_z) and ankle pitch from the angle of v in the foot's x-z plane;
4. Rz(yaw) Rx(roll) Ry(pitch) = R Rx(−ankle_roll) Ry(−knee − ankle_pitch), split as Z-X-Y angles.

Branches. The knee has one (limits in [0, π)); the ankle roll and the hip Z-X-Y split have two each
(roll ±π apart): all four are computed and the one inside the joint limits is taken; with roll limits
inside ±π/2 at most one is. Failures name the constraint and by how much, and every returned solution
reaches the target: FK(IK(T)) = T to better than 1e-10 m and 1e-10 rad (tolerances below).

Ill-conditioned spots, handled so that a reachable target always solves, with no NaN:
- near the straight knee the sole pose fixes the knee only to about 1e-8 rad (D changes with the
  square of the knee angle). Every knee angle whose ankle distance is within `REACH_TOL` of D reaches
  the target, so the solver picks, among those, the one that keeps hip and ankle pitch inside their
  limits (this is what makes a straight leg at a pitch limit solve exactly), and a leg straight to
  within REACH_TOL gets knee = 0 exactly rather than rounding noise of 1e-8 rad;
- the hip centre near the ankle roll axis: every ankle roll that moves the hip by less than
  `REACH_TOL` reaches the target (all of them on the axis, |v_y, v_z| < `SINGULAR_TOL`, where the
  roll is taken as 0 and the hip takes the rest of the rotation). When the four branches break a limit,
  the roll limits among those rolls are tried too: a target made by FK with the roll at its limit and
  the hip 1e-10 m off the axis came back 3e-9 rad beyond the limit (hypothesis found it), or on the
  axis with the hip roll beyond its own;
- the hip roll at ±π/2 (hip yaw and pitch axes aligned) lies outside the roll limits, so it is a limit
  failure; the yaw is taken as 0 there so that the failure's angles still reach the target.
"""

from __future__ import annotations

import enum
import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np

from hoap3_walk.ik.geometry import LegGeometry, check_side
from hoap3_walk.model.urdf import UrdfModel

REACH_TOL = 1e-12  # m: a hip-ankle distance this far outside the reach still solves (rounding of FK)
LIMIT_TOL = 1e-11  # rad: a joint this far outside its limit is clamped onto it (rounding), beyond is a failure
TIE_TOL = 1e-12  # rad: joints whose excesses differ by less are equally the worst (the first one is named)
SINGULAR_TOL = 1e-12  # m: the hip this close to the ankle roll axis leaves the ankle roll free
BRANCHES = ((1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))  # (ankle roll, hip split) branches, in order
ROTATION_TOL = 1e-9  # a target rotation farther than this from orthonormal (max |RᵀR − I|) is refused
_TWO_PI = 2.0 * math.pi


class FailureKind(enum.IntEnum):
    """Why a target has no solution. The values are the `kind` codes of `BatchSolution` (0 = solved)."""

    OUT_OF_REACH = 1  # the ankle is farther from the hip than the straight leg, or closer than the bent knee allows
    JOINT_LIMIT = 2  # the one geometric solution puts a joint outside its limits


@dataclass(frozen=True)
class JointViolation:
    """A joint of the geometric solution outside its limit: angle and the limit it passes (rad)."""

    joint: str
    value: float
    limit: float

    @property
    def excess(self) -> float:
        """How far beyond the limit (rad, >= 0)."""
        return abs(self.value - self.limit)


@dataclass(frozen=True)
class LegSolution:
    """Joint angles (rad) of one leg in `joint_names` order (hip yaw, roll, pitch, knee, ankle pitch, roll)."""

    side: str
    joint_names: tuple[str, ...]
    q: tuple[float, ...]
    ok: ClassVar[Literal[True]] = True

    def as_dict(self) -> dict[str, float]:
        """Joint name -> angle (rad)."""
        return dict(zip(self.joint_names, self.q, strict=True))

    def as_array(self) -> np.ndarray:
        """The six angles (rad) as an array."""
        return np.array(self.q)


@dataclass(frozen=True)
class IkFailure:
    """No solution. `amount` says by how much the target misses: m for OUT_OF_REACH, rad for JOINT_LIMIT.

    For OUT_OF_REACH, `distance_m` is the hip-ankle distance minus the nearest reach bound (positive: too
    far, negative: too close; too close also names the knee, the angle it would need and its limit). For
    JOINT_LIMIT, `joint`, `value`, `limit` give the worst violation and `violations` all of them, and
    `q_beyond_limits` the angles (rad) that reach the target ignoring the limits: not a solution.
    """

    side: str
    kind: FailureKind
    amount: float
    message: str
    joint: str | None = None
    value: float | None = None
    limit: float | None = None
    distance_m: float | None = None
    violations: tuple[JointViolation, ...] = ()
    q_beyond_limits: tuple[float, ...] | None = field(default=None, repr=False)
    ok: ClassVar[Literal[False]] = False


LegResult = LegSolution | IkFailure


@dataclass(frozen=True)
class BatchSolution:
    """Results for N targets, one row each, as arrays.

    `q` (N, 6) rad, `ok` (N,), `kind` (N,) 0 or a FailureKind value, `amount` (N,) (m or rad, as in
    IkFailure), `joint` (N,) the index of the worst joint for JOINT_LIMIT (else -1), `distance_m` (N,)
    as in IkFailure for OUT_OF_REACH (else 0).

    Rows that did not solve hold the angles beyond the limits (JOINT_LIMIT) or NaN (OUT_OF_REACH), so
    check `ok` before use; `result(i)` gives row i as a LegSolution or IkFailure with the full detail.
    """

    ik: LegIk
    q: np.ndarray
    ok: np.ndarray
    kind: np.ndarray
    amount: np.ndarray
    joint: np.ndarray
    distance_m: np.ndarray

    def __len__(self) -> int:
        return len(self.ok)

    def result(self, i: int) -> LegResult:
        """Row `i` as a LegSolution or a typed IkFailure."""
        if self.ok[i]:
            return LegSolution(self.ik.side, self.ik.joint_names, tuple(float(v) for v in self.q[i]))
        if self.kind[i] == FailureKind.OUT_OF_REACH:
            return self.ik.reach_failure(float(self.distance_m[i]))
        return self.ik.limit_failure([float(v) for v in self.q[i]])


def _pose_rows(sole_in_base: np.ndarray) -> list[list[float]]:
    """The target as nested lists after checking it is a finite rigid transform."""
    try:
        t = np.asarray(sole_in_base, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"sole pose must be a 4x4 array of numbers: {error}") from error
    if t.shape != (4, 4):
        raise ValueError(f"sole pose must be a 4x4 homogeneous transform, got shape {t.shape}")
    rows = t.tolist()
    if not all(math.isfinite(v) for row in rows for v in row):
        raise ValueError("sole pose contains NaN or infinite values")
    if max(abs(rows[3][0]), abs(rows[3][1]), abs(rows[3][2]), abs(rows[3][3] - 1.0)) > ROTATION_TOL:
        raise ValueError(f"sole pose bottom row must be [0, 0, 0, 1], got {rows[3]}")
    (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _) = rows[:3]
    worst = max(
        abs(r00 * r00 + r10 * r10 + r20 * r20 - 1.0),
        abs(r01 * r01 + r11 * r11 + r21 * r21 - 1.0),
        abs(r02 * r02 + r12 * r12 + r22 * r22 - 1.0),
        abs(r00 * r01 + r10 * r11 + r20 * r21),
        abs(r00 * r02 + r10 * r12 + r20 * r22),
        abs(r01 * r02 + r11 * r12 + r21 * r22),
    )
    det = r00 * (r11 * r22 - r12 * r21) - r01 * (r10 * r22 - r12 * r20) + r02 * (r10 * r21 - r11 * r20)
    if worst > ROTATION_TOL or det < 0.0:
        raise ValueError(f"sole pose rotation is not a rotation matrix (max |RᵀR − I| = {worst:.3g}, det = {det:.6g})")
    return rows


def _pose_batch(sole_in_base: np.ndarray) -> np.ndarray:
    """The (N, 4, 4) targets as a float array after checking each is a finite rigid transform."""
    try:
        t = np.asarray(sole_in_base, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"sole poses must be an (N, 4, 4) array of numbers: {error}") from error
    if t.ndim != 3 or t.shape[1:] != (4, 4):
        raise ValueError(f"sole poses must have shape (N, 4, 4), got {t.shape}")
    bad = ~np.isfinite(t).all(axis=(1, 2))
    if bad.any():
        raise ValueError(f"sole pose {int(np.argmax(bad))} contains NaN or infinite values")
    bottom = np.abs(t[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1, initial=0.0)
    rot = t[:, :3, :3]
    gram = np.abs(np.einsum("nki,nkj->nij", rot, rot) - np.eye(3)).max(axis=(1, 2), initial=0.0)
    bad = (bottom > ROTATION_TOL) | (gram > ROTATION_TOL) | (np.linalg.det(rot) < 0.0)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"sole pose {i} is not a rigid transform (max |RᵀR − I| = {gram[i]:.3g}, bottom row {t[i, 3].tolist()})"
        )
    return t


class LegIk:
    """Closed-form IK and FK of one leg; build with `from_urdf` or take the cached `leg_ik(side)`."""

    def __init__(self, geometry: LegGeometry) -> None:
        self.geometry = geometry
        self.side = geometry.side
        self.joint_names = geometry.joint_names
        self.lower = geometry.lower
        self.upper = geometry.upper
        self._a, self._b, self._c = geometry.thigh, geometry.shin, geometry.sole
        self._hip = geometry.hip
        self._dmax = self._a + self._b
        self._dab = abs(self._a - self._b)
        self._dmin = geometry.min_reach
        self._lower_arr = np.array(self.lower)
        self._upper_arr = np.array(self.upper)

    @classmethod
    def from_urdf(cls, urdf: UrdfModel | str | Path, side: str) -> LegIk:
        """The IK of leg `side` ("l" or "r") of a URDF (file or parsed)."""
        return cls(LegGeometry.from_urdf(urdf, side))

    # ---- failures -------------------------------------------------------------------------------

    def reach_failure(self, distance_m: float) -> IkFailure:
        """The OUT_OF_REACH failure for a hip-ankle distance `distance_m` beyond (+) or short of (−) the reach."""
        if distance_m > 0.0:
            message = (
                f"{self.side} sole target out of reach: the ankle is {distance_m:.6g} m beyond the "
                f"straight leg's {self._dmax:.6g} m from the hip"
            )
            return IkFailure(self.side, FailureKind.OUT_OF_REACH, distance_m, message, distance_m=distance_m)
        d = self._dmin + distance_m
        knee = self._knee_of(d)
        knee_name = self.joint_names[3]
        message = (
            f"{self.side} sole target out of reach: the ankle is {-distance_m:.6g} m closer to the hip than "
            f"the fully bent knee allows ({self._dmin:.6g} m); {knee_name} would need {knee:.6g} rad, "
            f"limit {self.upper[3]:.6g} rad"
        )
        return IkFailure(
            self.side,
            FailureKind.OUT_OF_REACH,
            -distance_m,
            message,
            joint=knee_name,
            value=knee,
            limit=self.upper[3],
            distance_m=distance_m,
        )

    def limit_failure(self, q: list[float]) -> IkFailure:
        """The JOINT_LIMIT failure for the geometric solution `q` (rad) that breaks at least one limit."""
        violations = []
        for name, value, lo, hi in zip(self.joint_names, q, self.lower, self.upper, strict=True):
            if value < lo - LIMIT_TOL:
                violations.append(JointViolation(name, value, lo))
            elif value > hi + LIMIT_TOL:
                violations.append(JointViolation(name, value, hi))
        largest = max(v.excess for v in violations)
        # ties within rounding go to the first joint, as in solve_legs, whose arithmetic rounds differently
        worst = next(v for v in violations if v.excess >= largest - TIE_TOL)
        others = "".join(f", {v.joint} {v.value:.6g} (limit {v.limit:.6g})" for v in violations if v is not worst)
        message = (
            f"{self.side} sole target needs {worst.joint} = {worst.value:.6g} rad, {worst.excess:.6g} rad "
            f"beyond its limit {worst.limit:.6g} rad{others}"
        )
        return IkFailure(
            self.side,
            FailureKind.JOINT_LIMIT,
            worst.excess,
            message,
            joint=worst.joint,
            value=worst.value,
            limit=worst.limit,
            violations=tuple(violations),
            q_beyond_limits=tuple(q),
        )

    # ---- per call -------------------------------------------------------------------------------

    def _knee_of(self, d: float) -> float:
        """Knee angle (rad, >= 0) for hip-ankle distance `d` (m), clamped to the geometric range."""
        d = min(max(d, self._dab), self._dmax)
        return 2.0 * math.atan2(
            math.sqrt((self._dmax - d) * (self._dmax + d)), math.sqrt((d - self._dab) * (d + self._dab))
        )

    def _alpha(self, knee: float) -> float:
        """Angle (rad) of the hip-to-ankle line from the thigh axis at knee angle `knee`."""
        return math.atan2(self._b * math.sin(knee), self._a + self._b * math.cos(knee))

    def _slope(self, knee: float) -> float:
        """d(alpha)/d(knee), the share of a knee change taken by the hip pitch at fixed ankle position."""
        a, b = self._a, self._b
        ck = math.cos(knee)
        den = a * a + b * b + 2.0 * a * b * ck
        return b * (b + a * ck) / den if den > 1e-300 else 0.5

    def solve(self, sole_in_base: np.ndarray) -> LegResult:
        """Joint angles (rad) that put the sole frame at `sole_in_base` (4x4, in base_link), or an IkFailure.

        Raises ValueError if the target is not a finite rigid transform.
        """
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = _pose_rows(sole_in_base)[:3]
        c = self._c
        hx, hy, hz = self._hip
        dx, dy, dz = hx - px - r02 * c, hy - py - r12 * c, hz - pz - r22 * c
        vx = r00 * dx + r10 * dy + r20 * dz
        vy = r01 * dx + r11 * dy + r21 * dz
        vz = r02 * dx + r12 * dy + r22 * dz
        d = math.sqrt(vx * vx + vy * vy + vz * vz)
        if d > self._dmax + REACH_TOL:
            return self.reach_failure(d - self._dmax)
        if d < self._dmin - REACH_TOL:
            return self.reach_failure(d - self._dmin)
        knee = self._knee_of(d)
        # Knee angles whose ankle distance is within REACH_TOL of d all reach the target (see module doc).
        k_lo = max(self._knee_of(d + REACH_TOL), self.lower[3])
        k_hi = min(self._knee_of(d - REACH_TOL), self.upper[3])
        rot = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
        best, best_excess = None, math.inf
        for ankle_branch, hip_branch in BRANCHES:
            ankle_roll = self._ankle_roll(vy, vz, ankle_branch)
            q, excess = self._branch(rot, vx, vy, vz, knee, k_lo, k_hi, ankle_roll, hip_branch)
            if excess == 0.0:
                return LegSolution(self.side, self.joint_names, tuple(q))
            if excess < best_excess:
                best, best_excess = q, excess
        for ankle_roll, hip_branch in self._rolls_at_limits(vy, vz):  # near the roll axis (module doc)
            q, excess = self._branch(rot, vx, vy, vz, knee, k_lo, k_hi, ankle_roll, hip_branch)
            if excess == 0.0:
                return LegSolution(self.side, self.joint_names, tuple(q))
            if excess < best_excess:
                best, best_excess = q, excess
        assert best is not None, "a branch's excess is finite (finite target, finite limits): the first one set best"
        return self.limit_failure(best)

    @staticmethod
    def _ankle_roll(vy: float, vz: float, ankle_branch: float) -> float:
        """The ankle roll (rad) of a branch (+1, -1: pi apart); 0 or pi on the roll axis, where it is free."""
        if math.hypot(vy, vz) < SINGULAR_TOL:
            return 0.0 if ankle_branch > 0 else math.pi
        return math.atan2(ankle_branch * vy, ankle_branch * vz)

    def _rolls_at_limits(self, vy: float, vz: float) -> Iterator[tuple[float, float]]:
        """(ankle roll (rad), hip branch) pairs at the roll limits that reach the target too.

        Those that move the hip less than REACH_TOL from either branch's computed roll (module doc).
        """
        arm = math.hypot(vy, vz)
        for limit in (self.lower[5], self.upper[5]):
            # either branch's roll (pi apart: the same line through the hip)
            if arm < SINGULAR_TOL or abs(math.remainder(limit - math.atan2(vy, vz), math.pi)) * arm <= REACH_TOL:
                yield limit, 1.0
                yield limit, -1.0

    def _branch(
        self,
        rot: tuple[float, ...],
        vx: float,
        vy: float,
        vz: float,
        knee: float,
        k_lo: float,
        k_hi: float,
        ankle_roll: float,
        hip_branch: float,
    ) -> tuple[list[float], float]:
        """One branch: the six angles (clamped onto limits within LIMIT_TOL) and the worst excess (rad)."""
        r00, r01, r02, r10, r11, r12, _, r21, r22 = rot
        ca, sa = math.cos(ankle_roll), math.sin(ankle_roll)
        wz = vy * sa + vz * ca  # v in the ankle-pitch frame: (vx, 0, wz)
        beta = math.atan2(vx, wz)
        alpha = self._alpha(knee)
        ankle_pitch = math.remainder(alpha - beta - knee, _TWO_PI)
        # Hip: M = Rz Rx Ry(pitch) = R Rx(-ankle_roll) Ry(beta - alpha). Its column 1, (-sy cr, cy cr, sr),
        # gives yaw and roll; pitch comes from row 0 of Rz(-yaw) M = Rx(roll) Ry(pitch), consistent with
        # that yaw even where cos(roll) = 0 leaves the yaw free (taken as 0 there).
        n01, n11, n21 = ca * r01 - sa * r02, ca * r11 - sa * r12, ca * r21 - sa * r22
        n2x, n2y = sa * r01 + ca * r02, sa * r11 + ca * r12
        phi = beta - alpha
        cp, sp = math.cos(phi), math.sin(phi)
        m00, m10 = cp * r00 - sp * n2x, cp * r10 - sp * n2y
        m02, m12 = sp * r00 + cp * n2x, sp * r10 + cp * n2y
        cr = math.hypot(n01, n11)
        hip_roll = math.atan2(n21, hip_branch * cr)
        hip_yaw = math.atan2(-hip_branch * n01, hip_branch * n11) if cr >= SINGULAR_TOL else 0.0
        cy, sy = math.cos(hip_yaw), math.sin(hip_yaw)
        hip_pitch = math.atan2(cy * m02 + sy * m12, cy * m00 + sy * m10)
        # Within the knee interval, hip pitch moves by -g and ankle pitch by g - 1 per unit of knee.
        lower, upper = self.lower, self.upper
        g = self._slope(knee)
        lo, hi = k_lo - knee, k_hi - knee
        for x0, s, x_lo, x_hi in ((hip_pitch, -g, lower[2], upper[2]), (ankle_pitch, g - 1.0, lower[4], upper[4])):
            if s > 0.0:
                lo, hi = max(lo, (x_lo - x0) / s), min(hi, (x_hi - x0) / s)
            elif s < 0.0:
                lo, hi = max(lo, (x_hi - x0) / s), min(hi, (x_lo - x0) / s)
            elif not x_lo <= x0 <= x_hi:
                lo, hi = 1.0, -1.0
        if lo > hi:  # the pitch limits cannot both be met: stay on the knee interval, report the violation
            lo, hi = k_lo - knee, k_hi - knee
        # Keep the knee from D, except that a straight-within-REACH_TOL leg gets knee 0 (not rounding noise).
        prefer = -knee if k_lo <= 0.0 else 0.0
        shift = min(max(prefer, lo), hi) if lo <= hi else 0.0
        if shift != 0.0:
            d_alpha = self._alpha(knee + shift) - alpha
            knee += shift
            hip_pitch = math.remainder(hip_pitch - d_alpha, _TWO_PI)
            ankle_pitch = math.remainder(ankle_pitch + d_alpha - shift, _TWO_PI)
        q = [hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll]
        worst = 0.0
        for i in range(6):
            value = q[i]
            if value < lower[i]:
                excess = lower[i] - value
                if excess <= LIMIT_TOL:
                    q[i] = lower[i]
                elif excess > worst:
                    worst = excess
            elif value > upper[i]:
                excess = value - upper[i]
                if excess <= LIMIT_TOL:
                    q[i] = upper[i]
                elif excess > worst:
                    worst = excess
        return q, worst

    # ---- vectorized -----------------------------------------------------------------------------

    def _knee_of_batch(self, d: np.ndarray) -> np.ndarray:
        d = np.clip(d, self._dab, self._dmax)
        return 2.0 * np.arctan2(
            np.sqrt((self._dmax - d) * (self._dmax + d)), np.sqrt((d - self._dab) * (d + self._dab))
        )

    def _alpha_batch(self, knee: np.ndarray) -> np.ndarray:
        return np.arctan2(self._b * np.sin(knee), self._a + self._b * np.cos(knee))

    def solve_batch(self, sole_in_base: np.ndarray) -> BatchSolution:
        """Solve N targets (N, 4, 4) at once; the same algorithm and results as `solve`, in numpy.

        Raises ValueError (naming the first bad index) if a target is not a finite rigid transform.
        """
        t = _pose_batch(sole_in_base)
        n = len(t)
        rot = t[:, :3, :3]
        ankle = t[:, :3, 3] + self._c * rot[:, :, 2]
        v = np.einsum("nki,nk->ni", rot, np.asarray(self._hip) - ankle)
        vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
        d = np.sqrt(vx * vx + vy * vy + vz * vz)
        too_far = d > self._dmax + REACH_TOL
        too_close = d < self._dmin - REACH_TOL
        knee0 = self._knee_of_batch(d)
        k_lo = np.maximum(self._knee_of_batch(d + REACH_TOL), self.lower[3])
        k_hi = np.minimum(self._knee_of_batch(d - REACH_TOL), self.upper[3])
        alpha0 = self._alpha_batch(knee0)
        ck = np.cos(knee0)
        a, b = self._a, self._b
        den = a * a + b * b + 2.0 * a * b * ck
        g = np.where(den > 1e-300, b * (b + a * ck) / np.where(den > 1e-300, den, 1.0), 0.5)
        singular = np.hypot(vy, vz) < SINGULAR_TOL
        best = _BatchBest(n)
        for ankle_branch, hip_branch in BRANCHES:
            ankle_roll = np.where(
                singular, 0.0 if ankle_branch > 0 else math.pi, np.arctan2(ankle_branch * vy, ankle_branch * vz)
            )
            best.keep(slice(None), *self._branch_batch(rot, v, knee0, k_lo, k_hi, alpha0, g, ankle_roll, hip_branch))
        # near the roll axis, the roll limits that reach the target as well, where the branches break a limit
        unsolved = (best.excess > 0.0) & ~(too_far | too_close)
        if unsolved.any():
            arm, roll = np.hypot(vy, vz), np.arctan2(vy, vz)
            for limit in (self.lower[5], self.upper[5]):
                off = np.abs(np.remainder(limit - roll + math.pi / 2, math.pi) - math.pi / 2)  # from either branch
                rows = np.flatnonzero(unsolved & (singular | (off * arm <= REACH_TOL)))
                if len(rows) == 0:
                    continue
                for hip_branch in (1.0, -1.0):
                    at_limit = np.full(len(rows), limit)
                    best.keep(
                        rows,
                        *self._branch_batch(
                            rot[rows],
                            v[rows],
                            knee0[rows],
                            k_lo[rows],
                            k_hi[rows],
                            alpha0[rows],
                            g[rows],
                            at_limit,
                            hip_branch,
                        ),
                    )
        best_q, best_excess, best_joint = best.q, best.excess, best.joint
        reach = too_far | too_close
        distance = np.where(too_far, d - self._dmax, np.where(too_close, d - self._dmin, 0.0))
        ok = ~reach & (best_excess == 0.0)
        kind = np.where(reach, int(FailureKind.OUT_OF_REACH), np.where(ok, 0, int(FailureKind.JOINT_LIMIT)))
        amount = np.where(reach, np.abs(distance), best_excess)
        best_q[reach] = np.nan
        best_joint[reach] = -1
        return BatchSolution(self, best_q, ok, kind.astype(np.int8), amount, best_joint, distance)

    def _branch_batch(
        self,
        rot: np.ndarray,
        v: np.ndarray,
        knee0: np.ndarray,
        k_lo: np.ndarray,
        k_hi: np.ndarray,
        alpha0: np.ndarray,
        g: np.ndarray,
        ankle_roll: np.ndarray,
        hip_branch: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """`_branch` for many targets: the angles (N, 6) rad and each joint's excess (N, 6) rad, 0 inside."""
        vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
        lower, upper = self._lower_arr, self._upper_arr
        ca, sa = np.cos(ankle_roll), np.sin(ankle_roll)
        wz = vy * sa + vz * ca
        beta = np.arctan2(vx, wz)
        ankle_pitch = np.remainder(alpha0 - beta - knee0 + math.pi, _TWO_PI) - math.pi
        r0, r1, r2 = rot[:, :, 0], rot[:, :, 1], rot[:, :, 2]
        n0 = ca * r1[:, 0] - sa * r2[:, 0]
        n1 = ca * r1[:, 1] - sa * r2[:, 1]
        n2 = ca * r1[:, 2] - sa * r2[:, 2]
        n2x, n2y = sa * r1[:, 0] + ca * r2[:, 0], sa * r1[:, 1] + ca * r2[:, 1]
        phi = beta - alpha0
        cp, sp = np.cos(phi), np.sin(phi)
        m00, m10 = cp * r0[:, 0] - sp * n2x, cp * r0[:, 1] - sp * n2y
        m02, m12 = sp * r0[:, 0] + cp * n2x, sp * r0[:, 1] + cp * n2y
        cr = np.hypot(n0, n1)
        hip_roll = np.arctan2(n2, cr * hip_branch)
        hip_yaw = np.where(cr >= SINGULAR_TOL, np.arctan2(-n0 * hip_branch, n1 * hip_branch), 0.0)
        cy, sy = np.cos(hip_yaw), np.sin(hip_yaw)
        hip_pitch = np.arctan2(cy * m02 + sy * m12, cy * m00 + sy * m10)
        lo, hi = k_lo - knee0, k_hi - knee0
        for x0, s, x_lo, x_hi in ((hip_pitch, -g, lower[2], upper[2]), (ankle_pitch, g - 1.0, lower[4], upper[4])):
            safe = np.where(s == 0.0, 1.0, s)
            first, second = (x_lo - x0) / safe, (x_hi - x0) / safe
            s_lo = np.where(
                s > 0.0, first, np.where(s < 0.0, second, np.where((x_lo <= x0) & (x0 <= x_hi), -np.inf, np.inf))
            )
            s_hi = np.where(
                s > 0.0, second, np.where(s < 0.0, first, np.where((x_lo <= x0) & (x0 <= x_hi), np.inf, -np.inf))
            )
            lo, hi = np.maximum(lo, s_lo), np.minimum(hi, s_hi)
        empty = lo > hi
        lo = np.where(empty, k_lo - knee0, lo)
        hi = np.where(empty, k_hi - knee0, hi)
        prefer = np.where(k_lo <= 0.0, -knee0, 0.0)
        shift = np.where(lo <= hi, np.minimum(np.maximum(prefer, lo), hi), 0.0)
        knee = knee0 + shift
        d_alpha = np.where(shift != 0.0, self._alpha_batch(knee) - alpha0, 0.0)
        hip_pitch = np.where(shift != 0.0, np.remainder(hip_pitch - d_alpha + math.pi, _TWO_PI) - math.pi, hip_pitch)
        ankle_pitch = np.where(
            shift != 0.0, np.remainder(ankle_pitch + d_alpha - shift + math.pi, _TWO_PI) - math.pi, ankle_pitch
        )
        q = np.stack([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=1)
        excess = np.maximum(lower - q, q - upper)
        q = np.where((excess > 0.0) & (excess <= LIMIT_TOL), np.clip(q, lower, upper), q)
        excess = np.where(excess > LIMIT_TOL, excess, 0.0)
        return q, excess

    # ---- forward kinematics ---------------------------------------------------------------------

    def fk_batch(self, q: np.ndarray, frame: str = "sole") -> np.ndarray:
        """Poses (N, 4, 4) in base_link of the `frame` ("sole" or "ankle") for joint angles q (N, 6) rad."""
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != 6:
            raise ValueError(f"joint angles must have shape (N, 6), got {q.shape}")
        if frame not in ("sole", "ankle"):
            raise ValueError(f"frame must be 'sole' or 'ankle', got {frame!r}")
        yaw, roll, pitch, knee, ankle_pitch, ankle_roll = q.T
        hip = _rz(yaw) @ _rx(roll) @ _ry(pitch)
        shank = np.stack([-self._b * np.sin(knee), np.zeros_like(knee), -self._a - self._b * np.cos(knee)], axis=1)
        foot = hip @ _ry(knee + ankle_pitch) @ _rx(ankle_roll)
        out = np.zeros((len(q), 4, 4))
        out[:, :3, :3] = foot
        out[:, :3, 3] = np.asarray(self._hip) + np.einsum("nij,nj->ni", hip, shank)
        if frame == "sole":
            out[:, :3, 3] -= self._c * foot[:, :, 2]
        out[:, 3, 3] = 1.0
        return out

    def fk(self, q: np.ndarray, frame: str = "sole") -> np.ndarray:
        """Pose (4x4) in base_link of the `frame` ("sole" or "ankle") for the six joint angles q (rad)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (6,):
            raise ValueError(f"joint angles must have shape (6,), got {q.shape}")
        return self.fk_batch(q[None, :], frame)[0]


def _rx(t: np.ndarray) -> np.ndarray:
    c, s, o, z = np.cos(t), np.sin(t), np.ones_like(t), np.zeros_like(t)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*t.shape, 3, 3)


def _ry(t: np.ndarray) -> np.ndarray:
    c, s, o, z = np.cos(t), np.sin(t), np.ones_like(t), np.zeros_like(t)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*t.shape, 3, 3)


def _rz(t: np.ndarray) -> np.ndarray:
    c, s, o, z = np.cos(t), np.sin(t), np.ones_like(t), np.zeros_like(t)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*t.shape, 3, 3)


class _BatchBest:
    """The best branch so far of each of n targets: the first with the least worst excess (as `solve`)."""

    def __init__(self, n: int) -> None:
        self.q = np.full((n, 6), np.nan)
        self.excess = np.full(n, np.inf)
        self.joint = np.full(n, -1)

    def keep(self, rows: slice | np.ndarray, q: np.ndarray, excess: np.ndarray) -> None:
        """Keep, of the targets `rows`, the branch angles `q` (k, 6) whose worst excess (k, 6) is lower."""
        worst = excess.max(axis=1)
        better = worst < self.excess[rows]
        index = np.arange(len(self.excess))[rows][better]
        self.q[index] = q[better]
        self.excess[index] = worst[better]
        first_worst = (excess[better] >= worst[better, None] - TIE_TOL).argmax(axis=1)  # ties: the first joint
        self.joint[index] = np.where(worst[better] > 0.0, first_worst, -1)


@functools.cache
def leg_ik(side: str) -> LegIk:
    """The IK of leg `side` ("l" or "r") of the package's HOAP-3 URDF (loaded once)."""
    from hoap3_walk.resources import urdf_path

    return LegIk.from_urdf(urdf_path(), check_side(side))


def solve_leg(side: str, sole_in_base: np.ndarray) -> LegResult:
    """Closed-form IK of the HOAP-3 leg `side`: the sole pose (4x4, base_link) -> LegSolution | IkFailure."""
    return leg_ik(side).solve(sole_in_base)


def solve_legs(side: str, sole_in_base: np.ndarray) -> BatchSolution:
    """Vectorized `solve_leg` over N targets (N, 4, 4)."""
    return leg_ik(side).solve_batch(sole_in_base)


def leg_fk(side: str, q: np.ndarray, frame: str = "sole") -> np.ndarray:
    """Forward kinematics of the HOAP-3 leg `side`: six angles (rad) -> the sole (or ankle) pose (4x4)."""
    return leg_ik(side).fk(q, frame)
