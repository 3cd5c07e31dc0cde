"""gmapping's odometry motion model, vectorised over particles.

The odometry step ``d = old⁻¹ ∘ new`` (in the old robot frame) is corrupted with zero-mean
Gaussian noise whose standard deviations grow with the motion, then applied to every particle.
Parameter meanings follow the gmapping documentation (wiki.ros.org/gmapping):
srr translation-from-translation, srt translation-from-rotation, str rotation-from-translation,
stt rotation-from-rotation; as upstream, the lateral/longitudinal cross term is 0.3·srr.
"""
from __future__ import annotations

import numpy as np

from diffbot_base.geometry import compose, relative


def motion_std(step, srr: float, srt: float, str_: float, stt: float) -> np.ndarray:
    """Standard deviations (x, y, yaw) of the noise on an odometry step (x, y, yaw)."""
    dx, dy, dyaw = np.abs(np.asarray(step, float))
    sxy = 0.3 * srr
    trans = np.hypot(dx, dy)
    return np.array([srr * dx + srt * dyaw + sxy * dy,
                     srr * dy + srt * dyaw + sxy * dx,
                     stt * dyaw + str_ * trans])


def sample_motion(poses: np.ndarray, odom_old, odom_new, srr: float, srt: float, str_: float,
                  stt: float, rng: np.random.Generator) -> np.ndarray:
    """Particles (N, 3) moved by the odometry step odom_old → odom_new with sampled noise."""
    step = relative(odom_old, odom_new)
    std = motion_std(step, srr, srt, str_, stt)
    noisy = step[None, :] + rng.standard_normal((len(poses), 3)) * std[None, :]
    return compose(poses, noisy)
