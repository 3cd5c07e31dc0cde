"""2-D rigid transforms on pose arrays ``[..., (x, y, yaw)]`` (metres, radians), broadcasting."""
from __future__ import annotations

import numpy as np

from diffbot_base.kinematics import wrap_angle


def compose(a, b) -> np.ndarray:
    """a ∘ b: pose b (expressed in frame a) taken into a's parent frame."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a) -> np.ndarray:
    """a⁻¹, so that compose(a, inverse(a)) is the identity."""
    a = np.asarray(a, float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(-a[..., 2])], axis=-1)


def relative(a, b) -> np.ndarray:
    """a⁻¹ ∘ b: pose b expressed in frame a (gmapping's absoluteDifference)."""
    return compose(inverse(a), b)
