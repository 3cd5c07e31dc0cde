"""Conversions between ROS messages and the plain values of the diffbot_base library (the
arithmetic is :mod:`diffbot_base.geometry`'s)."""
from __future__ import annotations

from typing import List, Sequence

from geometry_msgs.msg import Quaternion

from . import geometry


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """geometry_msgs/Quaternion of a rotation by yaw [rad] about z."""
    x, y, z, w = geometry.yaw_to_quaternion(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw [rad] in [-pi, pi] of a geometry_msgs/Quaternion (roll and pitch ignored)."""
    return geometry.quaternion_to_yaw(q.x, q.y, q.z, q.w)


def diagonal_covariance(diagonal: Sequence[float]) -> List[float]:
    """Row-major 6x6 covariance (x, y, z, roll, pitch, yaw) with the given diagonal."""
    cov = [0.0] * 36
    for i, value in enumerate(diagonal):
        cov[7 * i] = float(value)
    return cov
