"""The one 2-D pose algebra and quaternion toolbox of the workspace (numpy only, no ROS import).

Poses are ``(x, y, yaw)`` [m, m, rad]; every pose function takes one pose or an array
``[..., 3]`` of them (broadcasting) and returns a numpy array of the same shape. Quaternions are
plain ``(x, y, z, w)`` values; the message-side wrappers live in :mod:`diffbot_base.conversions`.

One rule for a quaternion that is not a rotation (zero norm, or a NaN/Inf component): it is the
identity — the convention RViz follows for an all-zero orientation. Code that must refuse such
a quaternion instead (move_base refuses a goal with one, as upstream's ``isQuaternionValid``)
asks :func:`quaternion_is_valid` first.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np

Quaternion4 = Tuple[float, float, float, float]

_MIN_NORM2 = 1e-12     # below this squared norm a quaternion is "zero"


def wrap_angle(angle):
    """An angle [rad] (scalar or array) wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# poses ------------------------------------------------------------------------------------------
def compose(a, b) -> np.ndarray:
    """a ∘ b: pose b, given in frame a, expressed in a's parent frame."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a) -> np.ndarray:
    """a⁻¹, so that ``compose(a, inverse(a))`` is the identity."""
    a = np.asarray(a, float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(-a[..., 2])], axis=-1)


def relative(a, b) -> np.ndarray:
    """a⁻¹ ∘ b: pose b expressed in frame a (gmapping's ``absoluteDifference``)."""
    return compose(inverse(a), b)


def transform_points(points, pose) -> np.ndarray:
    """Points ``(N, 2)`` given in the frame placed at ``pose`` (x, y, yaw), in the parent frame."""
    p = np.asarray(points, float).reshape(-1, 2)
    x, y, yaw = (float(v) for v in pose)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]])


def as_tuple(pose) -> Tuple[float, float, float]:
    """One pose as a tuple of Python floats (for messages and logs)."""
    x, y, yaw = np.asarray(pose, float).reshape(3)
    return float(x), float(y), float(yaw)


# quaternions ------------------------------------------------------------------------------------
def quaternion_is_valid(x: float, y: float, z: float, w: float) -> bool:
    """Finite, with a norm that is not (close to) zero: a quaternion that can be normalised."""
    vals = (x, y, z, w)
    if not all(math.isfinite(v) for v in vals):
        return False
    return sum(v * v for v in vals) >= 1e-6


def normalize_quaternion(x: float, y: float, z: float, w: float) -> Quaternion4:
    """The unit quaternion of (x, y, z, w); the identity if it is zero or not finite."""
    n2 = x * x + y * y + z * z + w * w
    if not math.isfinite(n2) or n2 < _MIN_NORM2:
        return 0.0, 0.0, 0.0, 1.0
    n = math.sqrt(n2)
    return x / n, y / n, z / n, w / n


def yaw_to_quaternion(yaw: float) -> Quaternion4:
    """(x, y, z, w) of a rotation by yaw [rad] about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] in [-pi, pi] of a quaternion (roll and pitch ignored; 0 for the zero quaternion)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rpy_to_quaternion(roll: float, pitch: float, yaw: float) -> Quaternion4:
    """(x, y, z, w) of the fixed-axis roll-pitch-yaw rotation (URDF and tf convention)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (normalised first; the identity if it is not a rotation)."""
    x, y, z, w = normalize_quaternion(x, y, z, w)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose2d_to_matrix(pose) -> np.ndarray:
    """4x4 homogeneous matrix of a planar pose (x, y, yaw): a rotation by yaw about z, at (x, y, 0)."""
    x, y, yaw = (float(v) for v in pose)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def matrix_to_yaw(m) -> float:
    """Yaw [rad] in [-pi, pi] of a 3x3 rotation or a 4x4 homogeneous matrix: the heading of its
    x axis in the parent's xy plane (roll and pitch ignored)."""
    m = np.asarray(m, float)
    return math.atan2(m[1, 0], m[0, 0])


def homogeneous_matrix(translation, quaternion) -> np.ndarray:
    """4x4 homogeneous matrix of a translation (x, y, z) and a rotation quaternion (x, y, z, w)."""
    m = np.eye(4)
    m[:3, :3] = quaternion_to_matrix(*quaternion)
    m[:3, 3] = [float(v) for v in translation]
    return m


# frame ids --------------------------------------------------------------------------------------
def strip_frame(frame_id: str) -> str:
    """tf2 frame id without the leading slash that old bags and drivers carry."""
    return frame_id.lstrip("/")
