"""Conversions between core types (numpy arrays, 4x4 transforms, seconds) and ROS messages."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from visualization_msgs.msg import Marker, MarkerArray

from hoap3_walk.model.rotations import matrix_from_quaternion, quaternion_from_matrix


def pose_from_matrix(transform: np.ndarray) -> Pose:
    """geometry_msgs/Pose of a 4x4 transform."""
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in transform[:3, 3])
    x, y, z, w = quaternion_from_matrix(transform[:3, :3])
    pose.orientation = Quaternion(x=x, y=y, z=z, w=w)
    return pose


def matrix_from_pose(pose: Pose) -> np.ndarray:
    """4x4 transform of a geometry_msgs/Pose."""
    transform = np.eye(4)
    o = pose.orientation
    transform[:3, :3] = matrix_from_quaternion(o.x, o.y, o.z, o.w)
    transform[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return transform


def vector3(values: np.ndarray) -> Vector3:
    """geometry_msgs/Vector3 of a 3-vector."""
    return Vector3(x=float(values[0]), y=float(values[1]), z=float(values[2]))


def stamp(seconds: float) -> Time:
    """builtin_interfaces/Time of a time in seconds."""
    nanoseconds = round(seconds * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds(time: Time) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return time.sec + time.nanosec * 1e-9


def obstacle_markers(world, time: Time) -> MarkerArray:
    """The obstacles of a world as a MarkerArray in `map`.

    One LINE_STRIP per obstacle: its points are the footprint polygon on the floor (closed), its
    scale.z is the obstacle's height (m).
    """
    markers = MarkerArray()
    for i, obstacle in enumerate([] if world is None else world.obstacles):
        marker = Marker(ns="obstacles", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
        marker.header.stamp, marker.header.frame_id = time, "map"
        footprint = np.asarray(obstacle.footprint(), dtype=float)
        marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in [*footprint, footprint[0]]]
        marker.scale.x, marker.scale.z = 0.01, float(obstacle.height)
        marker.pose.orientation.w = 1.0
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = 0.55, 0.45, 0.35, 1.0
        markers.markers.append(marker)
    return markers
