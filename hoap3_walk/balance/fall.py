"""Fall detection from the IMU and the tracked base height."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoap3_walk.balance.controller import LowPass


@dataclass(frozen=True)
class FallLimits:
    """When the robot counts as fallen."""

    max_tilt: float = math.radians(35.0)  # rad, torso tilt from the vertical (the IMU's gravity direction)
    min_base_height: float = 0.15  # m, base_link above the floor (tracking)
    max_gyro: float = 3.0  # rad/s, a tumble
    upright_time: float = 0.5  # s upright and still before a fallen robot counts as standing again


class FallDetector:
    """Tilt from the accelerometer's gravity direction (low-passed), base height and gyro rate."""

    def __init__(self, limits: FallLimits | None = None) -> None:
        self.limits = limits or FallLimits()
        self.gravity = LowPass(cutoff_hz=8.0)  # fast enough to see a fall within 0.2 s
        self.fallen = False
        self.reason = ""
        self.upright_since: float | None = None
        self.tilt = 0.0

    def update_imu(self, time: float, accel: np.ndarray, gyro: np.ndarray) -> bool:
        """Take an IMU sample (m/s^2 specific force and rad/s in imu_link); return `fallen`."""
        accel, gyro = np.asarray(accel, dtype=float), np.asarray(gyro, dtype=float)
        if accel.shape != (3,) or gyro.shape != (3,) or not (np.all(np.isfinite(accel)) and np.all(np.isfinite(gyro))):
            return self.fallen
        direction = self.gravity.update(accel, time)
        norm = float(np.linalg.norm(direction))
        if norm > 1e-6:
            self.tilt = math.acos(min(1.0, max(-1.0, direction[2] / norm)))
        if self.tilt > self.limits.max_tilt:
            self._fall(time, f"torso tilted {math.degrees(self.tilt):.0f} degrees")
        elif float(np.linalg.norm(gyro)) > self.limits.max_gyro:
            self._fall(time, f"tumbling at {float(np.linalg.norm(gyro)):.1f} rad/s")
        else:
            self._upright(time)
        return self.fallen

    def update_height(self, time: float, height: float) -> bool:
        """Take the tracked base height (m); return `fallen`."""
        if math.isfinite(height) and height < self.limits.min_base_height:
            self._fall(time, f"base at {height:.3f} m")
        return self.fallen

    def _fall(self, time: float, reason: str) -> None:
        if not self.fallen:
            self.fallen, self.reason = True, reason
        self.upright_since = None

    def _upright(self, time: float) -> None:
        if not self.fallen:
            return
        if self.upright_since is None:
            self.upright_since = time
        elif time - self.upright_since >= self.limits.upright_time:
            self.fallen, self.reason, self.upright_since = False, "", None

    def reset(self) -> None:
        """Forget everything (after the robot was reset)."""
        self.gravity.reset()
        self.fallen, self.reason, self.upright_since, self.tilt = False, "", None, 0.0
