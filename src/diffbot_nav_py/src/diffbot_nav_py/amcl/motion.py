"""Odometry motion models of amcl (amcl_odom.cpp), vectorised over all particles.

``sample_motion`` moves every particle by the odometric displacement between two odometry
poses, with noise. The four upstream models:

- ``diff``: Probabilistic Robotics' sample_motion_model_odometry (rot1, trans, rot2) with the
  rotations folded to within pi (backward motion is as noisy as forward motion) and rot1 = 0
  below 1 cm of translation. As upstream, the legacy model passes the *variance* expression
  ``alpha1·rot² + alpha2·trans²`` where a standard deviation belongs;
- ``diff-corrected``: the same with the square root (the textbook model; the alphas are then
  variances per squared unit of motion, and must be much smaller than the legacy defaults);
- ``omni`` / ``omni-corrected``: translation, strafe (alpha5) and rotation noise for
  holonomic bases, legacy and square-rooted.

Units: metres and radians; the particles are an (N, 3) float array [x, y, yaw] in the map frame,
updated in place; yaw is wrapped to [-pi, pi).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from diffbot_base.geometry import wrap_angle

MIN_TRANSLATION_FOR_BEARING = 0.01  # [m] below this rot1 = 0 (in-place rotation)


def odometry_delta(old_pose: Sequence[float], new_pose: Sequence[float]) -> np.ndarray:
    """(dx, dy, dyaw) between two odometry poses, in the odometry frame (as amcl_node)."""
    return np.array([new_pose[0] - old_pose[0], new_pose[1] - old_pose[1],
                     float(wrap_angle(new_pose[2] - old_pose[2]))])


def _fold(angle: float) -> float:
    """|angle| folded to within pi/2 of 0 or pi: min(|angle - 0|, |angle - pi|)."""
    return min(abs(float(wrap_angle(angle))), abs(float(wrap_angle(angle - np.pi))))


def sample_motion(particles: np.ndarray, delta: Sequence[float], old_yaw: float, model: str,
                  alphas: Sequence[float], rng: np.random.Generator,
                  noise_scale: float = 1.0) -> np.ndarray:
    """Apply the odometric motion ``delta`` = (dx, dy, dyaw) to every particle, with noise.

    ``delta`` is new odometry pose minus old one in the odometry frame, ``old_yaw`` the old
    odometry yaw [rad] (needed to express the translation in the robot frame). ``alphas`` are
    odom_alpha1..5. ``noise_scale`` (>= 0, 1 = upstream) multiplies every noise standard
    deviation (diffbot: the odometry reports itself less reliable, e.g. wheel slip). Returns
    ``particles`` (modified in place).
    """
    a1, a2, a3, a4, a5 = (float(a) for a in alphas)
    dx, dy, dyaw = (float(d) for d in delta)
    k = float(noise_scale)
    if not k >= 0.0:
        raise ValueError(f"noise_scale must be >= 0, got {noise_scale!r}")
    n = particles.shape[0]
    if n == 0:
        return particles
    trans = float(np.hypot(dx, dy))
    yaw = particles[:, 2]
    if model in ("diff", "diff-corrected"):
        rot1 = 0.0 if trans < MIN_TRANSLATION_FOR_BEARING else float(wrap_angle(np.arctan2(dy, dx) - old_yaw))
        rot2 = float(wrap_angle(dyaw - rot1))
        rot1_n, rot2_n = _fold(rot1), _fold(rot2)
        sd_rot1 = a1 * rot1_n ** 2 + a2 * trans ** 2
        sd_trans = a3 * trans ** 2 + a4 * rot1_n ** 2 + a4 * rot2_n ** 2
        sd_rot2 = a1 * rot2_n ** 2 + a2 * trans ** 2
        if model == "diff-corrected":
            sd_rot1, sd_trans, sd_rot2 = np.sqrt(sd_rot1), np.sqrt(sd_trans), np.sqrt(sd_rot2)
        sd_rot1, sd_trans, sd_rot2 = sd_rot1 * k, sd_trans * k, sd_rot2 * k
        noise = rng.standard_normal((3, n))
        rot1_hat = rot1 - sd_rot1 * noise[0]
        trans_hat = trans - sd_trans * noise[1]
        rot2_hat = rot2 - sd_rot2 * noise[2]
        heading = yaw + rot1_hat
        particles[:, 0] += trans_hat * np.cos(heading)
        particles[:, 1] += trans_hat * np.sin(heading)
        heading += rot2_hat
        particles[:, 2] = wrap_angle(heading)
    elif model in ("omni", "omni-corrected"):
        sd_trans = a3 * trans ** 2 + a1 * dyaw ** 2
        sd_rot = a4 * dyaw ** 2 + a2 * trans ** 2
        sd_strafe = a1 * dyaw ** 2 + a5 * trans ** 2
        if model == "omni-corrected":
            sd_trans, sd_rot, sd_strafe = np.sqrt(sd_trans), np.sqrt(sd_rot), np.sqrt(sd_strafe)
        sd_trans, sd_rot, sd_strafe = sd_trans * k, sd_rot * k, sd_strafe * k
        noise = rng.standard_normal((3, n))
        bearing = float(np.arctan2(dy, dx) - old_yaw) + yaw
        cs, sn = np.cos(bearing), np.sin(bearing)
        trans_hat = trans + sd_trans * noise[0]
        rot_hat = dyaw + sd_rot * noise[1]
        strafe_hat = sd_strafe * noise[2]
        particles[:, 0] += trans_hat * cs + strafe_hat * sn
        particles[:, 1] += trans_hat * sn - strafe_hat * cs
        particles[:, 2] = wrap_angle(yaw + rot_hat)
    else:
        raise ValueError(f"unknown odom_model_type {model!r}")
    return particles
