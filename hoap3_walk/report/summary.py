"""Summary metrics of a walk: goal errors, deviation from the planned path."""

from __future__ import annotations

import math

import numpy as np
import shapely

from hoap3_walk.gait.planar import wrap_angle


def goal_errors(final_xy_yaw: tuple[float, float, float], goal: tuple[float, float, float]) -> tuple[float, float]:
    """Distance (m) and heading error (deg) between where the robot ended and the goal."""
    distance = math.hypot(final_xy_yaw[0] - goal[0], final_xy_yaw[1] - goal[1])
    return distance, abs(math.degrees(wrap_angle(final_xy_yaw[2] - goal[2])))


def path_deviation_rms(points: np.ndarray, path: np.ndarray) -> float:
    """RMS distance (m) of floor points (N x 2, e.g. base_footprint) from a polyline (K x 2)."""
    points, path = np.asarray(points, dtype=float), np.asarray(path, dtype=float)
    if len(points) == 0 or len(path) < 2:
        return math.nan
    line = shapely.LineString(path)
    distances = shapely.distance(shapely.points(points), line)
    return float(np.sqrt(np.mean(np.square(distances))))
