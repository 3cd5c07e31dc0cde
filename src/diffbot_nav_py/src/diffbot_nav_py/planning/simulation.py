"""Forward simulation of velocity samples (base_local_planner's generateTrajectory), vectorised.

No ROS. Every sample (vx, vy, vθ) is simulated for sim_time from the robot's pose and velocity,
accelerating at acc_lim_* toward it, all samples and all steps at once in one numpy array.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np

from .trajectory_config import TrajectoryPlannerConfig


def num_steps(config: TrajectoryPlannerConfig, samples: np.ndarray) -> np.ndarray:
    """Simulated steps per sample: sim_granularity apart in distance, angular_sim_granularity in yaw."""
    c = config
    dist = np.hypot(samples[:, 0], samples[:, 1]) * c.sim_time
    ang = np.abs(samples[:, 2]) * c.sim_time
    n = (np.maximum(dist / c.sim_granularity, ang / c.angular_sim_granularity) + 0.5).astype(int)
    return np.maximum(n, 1)


def simulate(config: TrajectoryPlannerConfig, pose, vel,
             samples: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (K, S, 3) evaluated at each step (upstream's order: check, then accelerate, move).

    Upstream's step loop, vectorised over the steps too: before a sample's velocity is
    reached it changes by exactly ±acc·dt per step, so the velocities are a running sum
    (np.add.accumulate adds in sequence, like the loop) until the first step that snaps to
    the sample; positions and yaw are running sums of the per-step increments (0 once a
    rollout has run its own step count). Same float operations in the same order as the
    loop: the poses are bit-identical to it (tested).
    """
    c = config
    samples = np.asarray(samples, dtype=float).reshape(-1, 3)
    steps = num_steps(c, samples)
    S = int(steps.max())
    dt = c.sim_time / steps
    K = len(samples)
    acc = np.array([c.acc_lim_x, c.acc_lim_y, c.acc_lim_theta])
    lim = acc[None, :] * dt[:, None]
    v0 = np.broadcast_to(np.asarray(vel, dtype=float), (K, 3))
    v = np.empty((3, K, S))                       # velocity used in step i, per component
    for j in range(3):
        s, lj = samples[:, j:j + 1], lim[:, j:j + 1]
        if np.all(s == v0[:, j:j + 1]):           # already there: the loop keeps it
            v[j] = s
            continue
        run = np.empty((K, S + 1))                # v0, v0 ± lim, (v0 ± lim) ± lim, ...
        run[:, 0] = v0[:, j]
        run[:, 1:] = np.sign(s - v0[:, j:j + 1]) * lj
        np.add.accumulate(run, axis=1, out=run)
        snapped = np.abs(s - run[:, :S]) < lj
        np.logical_or.accumulate(snapped, axis=1, out=snapped)
        np.copyto(v[j], np.where(snapped, s, run[:, 1:]))
    v = np.moveaxis(v, 0, -1)
    active = np.arange(S)[None, :] < steps[:, None]
    dtc = dt[:, None]
    poses = np.empty((K, S, 3))
    th = poses[..., 2]
    th[:, 0] = float(pose[2])
    th[:, 1:] = np.where(active, v[..., 2] * dtc, 0.0)[:, :-1]
    np.add.accumulate(th, axis=1, out=th)
    # without sideways velocity (any differential drive) vy·cos(π/2 + θ) is ±0 and adding
    # it changes nothing: skip those two trigonometric passes
    strafe = bool(np.any(v[..., 1] != 0.0))
    for j, trig in enumerate((np.cos, np.sin)):
        step = v[..., 0] * trig(th)
        if strafe:
            step = step + v[..., 1] * trig(math.pi / 2 + th)
        out = poses[..., j]
        out[:, 0] = float(pose[j])
        out[:, 1:] = np.where(active, step * dtc, 0.0)[:, :-1]
        np.add.accumulate(out, axis=1, out=out)
    return poses, steps, dt
