"""Conversions between ROS messages and the plain values of the diffbot_base library."""
from __future__ import annotations

import math
from typing import List, Sequence, Tuple

from geometry_msgs.msg import Quaternion


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Quaternion of a rotation by yaw [rad] about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw [rad] in [-pi, pi] of a quaternion (roll and pitch ignored)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def diagonal_covariance(diagonal: Sequence[float]) -> List[float]:
    """Row-major 6x6 covariance (x, y, z, roll, pitch, yaw) with the given diagonal."""
    cov = [0.0] * 36
    for i, value in enumerate(diagonal):
        cov[7 * i] = float(value)
    return cov


def rpy_to_quaternion(roll: float, pitch: float, yaw: float) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of the fixed-axis roll-pitch-yaw rotation (URDF and tf convention)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quaternion_to_matrix(x: float, y: float, z: float, w: float):
    """3x3 rotation matrix (numpy) of a quaternion (normalised first; identity if zero)."""
    import numpy as np
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0 or not math.isfinite(n):
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
