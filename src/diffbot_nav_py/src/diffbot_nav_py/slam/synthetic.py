"""Synthetic worlds, trajectories and scans for tests and benchmarks (no ROS).

A world is a bool occupancy grid (:mod:`diffbot_nav_py.grid` conventions); scans are ray cast
from ground-truth poses with :func:`diffbot_nav_py.grid.raycast`; odometry is the ground-truth
motion corrupted step by step with seeded Gaussian noise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from diffbot_base.geometry import compose, relative, wrap_angle

from ..grid import GridInfo, raycast


@dataclass
class World:
    occupied: np.ndarray   # (H, W) bool
    info: GridInfo


def room_world(resolution: float = 0.05) -> World:
    """A 12 m x 8 m room (origin at -1, -1) with a dividing wall with a door and two pillars."""
    info = GridInfo(resolution, int(round(14 / resolution)), int(round(10 / resolution)), -1.0, -1.0)
    occ = np.zeros(info.shape, dtype=bool)
    x, y = info.cell_to_world(np.arange(info.width), np.arange(info.height))
    X, Y = np.meshgrid(x, y)
    t = 0.1
    occ |= (np.abs(X - 0.0) < t) & (Y > -0.1) & (Y < 8.1)
    occ |= (np.abs(X - 12.0) < t) & (Y > -0.1) & (Y < 8.1)
    occ |= (np.abs(Y - 0.0) < t) & (X > -0.1) & (X < 12.1)
    occ |= (np.abs(Y - 8.0) < t) & (X > -0.1) & (X < 12.1)
    # dividing wall at x = 6 with a 1.6 m door around y = 4
    occ |= (np.abs(X - 6.0) < t) & (((Y > 0) & (Y < 3.2)) | ((Y > 4.8) & (Y < 8)))
    # pillars and a box
    occ |= (np.hypot(X - 3.0, Y - 2.0) < 0.25)
    occ |= (np.hypot(X - 9.0, Y - 6.0) < 0.3)
    occ |= (np.abs(X - 2.5) < 0.4) & (np.abs(Y - 6.0) < 0.3)
    occ |= (np.abs(X - 9.5) < 0.3) & (np.abs(Y - 1.8) < 0.5)
    return World(occ, info)


def loop_trajectory(step: float = 0.05, turn_step: float = 0.1) -> np.ndarray:
    """Poses (K, 3) of a loop through both halves of :func:`room_world` (through the door).

    Straight legs in ``step`` m increments; at each waypoint the robot turns in place in
    ``turn_step`` rad increments (a narrow field of view needs overlap between scans).
    """
    waypoints = np.array([[1.5, 4.0], [4.5, 4.0], [7.5, 4.0], [10.5, 4.0], [10.5, 6.8], [7.5, 6.8],
                          [7.5, 4.0], [4.5, 4.0], [4.5, 1.2], [1.5, 1.2], [1.5, 4.0]])
    poses = []
    yaw = 0.0
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        seg = b - a
        new_yaw = np.arctan2(seg[1], seg[0])
        turn = wrap_angle(new_yaw - yaw)
        for k in range(1, int(np.ceil(abs(turn) / turn_step))):
            poses.append([a[0], a[1], yaw + turn * k / np.ceil(abs(turn) / turn_step)])
        yaw = new_yaw
        n = max(int(np.hypot(*seg) / step), 1)
        for k in range(n):
            p = a + seg * (k / n)
            poses.append([p[0], p[1], yaw])
    poses.append([waypoints[-1][0], waypoints[-1][1], yaw])
    poses = np.array(poses)
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses


def simulate_scans(world: World, poses: np.ndarray, angles: np.ndarray, max_range: float,
                   laser_offset=(0.0, 0.0), noise: float = 0.0,
                   rng: np.random.Generator | None = None) -> np.ndarray:
    """Ranges (K, B) seen from base poses (K, 3) by a laser at ``laser_offset`` in the base frame.

    Rays that hit nothing within ``max_range`` come back as +inf (REP-117 "no return").
    The ray caster returns the distance to the boundary of the wall cell, which ``floor`` puts in
    the wall cell from one side and in the free cell before it from the other; the ranges are
    therefore lengthened by a quarter cell so the end point lies inside the wall from either side.
    """
    lx, ly = laser_offset
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    ox = poses[:, 0] + c * lx - s * ly
    oy = poses[:, 1] + s * lx + c * ly
    ranges = raycast(world.occupied, world.info, ox[:, None], oy[:, None],
                     poses[:, 2:3] + np.asarray(angles)[None, :], max_range)
    miss = ranges >= max_range
    ranges = ranges + 0.25 * world.info.resolution
    if noise > 0:
        rng = rng or np.random.default_rng(0)
        ranges = ranges + rng.normal(0.0, noise, ranges.shape)
    return np.where(miss, np.inf, ranges)


def noisy_odometry(poses: np.ndarray, trans_noise: float, rot_noise: float, rng: np.random.Generator,
                   drift: float = 0.0) -> np.ndarray:
    """Odometry poses (K, 3): each true step with its translation/rotation scaled by noise.

    Each step's (dx, dy, dyaw) gets Gaussian noise with std trans_noise·|translation| and
    rot_noise·|rotation| + ``drift``·|translation| (a systematic heading bias per metre is
    ``drift`` rad/m, the way a wheel-diameter mismatch bends a straight line).
    """
    odom = [poses[0].copy()]
    for a, b in zip(poses[:-1], poses[1:]):
        step = relative(a, b)
        trans = np.hypot(step[0], step[1])
        noisy = step.copy()
        noisy[0:2] += rng.normal(0.0, trans_noise * trans + 1e-12, 2)
        noisy[2] += rng.normal(0.0, rot_noise * abs(step[2]) + 1e-12) + drift * trans
        odom.append(compose(odom[-1], noisy))
    return np.array(odom)

