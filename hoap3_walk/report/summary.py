"""Summary metrics of a walk: goal errors, deviation from the planned path."""

from __future__ import annotations

import math

import numpy as np
import shapely

from hoap3_walk.follow.steps import midpoint
from hoap3_walk.gait.planar import Pose2D, wrap_angle
from hoap3_walk.model.kinematics import RobotModel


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


def base_footprint(model: RobotModel, joints: dict[str, float], base: np.ndarray) -> Pose2D:
    """REP-120 base_footprint of the robot: the midpoint of the soles on the floor, at their mean heading.

    `joints` are the joint angles (rad) by name and `base` the base_link pose (4x4, m) in `map`. Unlike
    base_link, which sways some 5 cm towards each support foot, this is where the robot stands on its path.
    """
    poses = model.link_poses(joints, base)
    return midpoint({side: Pose2D.from_matrix(poses[f"{side}_sole"]) for side in ("l", "r")})
