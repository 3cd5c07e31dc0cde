"""Shared fixtures of the amcl tests: a hand-made, non-symmetric room and a ray-cast laser.

Used by the unit tests (test_amcl*.py) and by make_amcl_bags.py (the rostest bags). No ROS.
"""
from __future__ import annotations

import math

import numpy as np

from diffbot_nav_py.grid import GridInfo, raycast
from diffbot_nav_py.mapio import OccupancyMap

RESOLUTION = 0.05


def room_map(resolution: float = RESOLUTION) -> OccupancyMap:
    """A 10 m x 8 m room (origin (-1, -1)) with walls, an L-shaped block, a pillar and a box.

    Nothing in it is symmetric, so a wide scan fixes the pose uniquely. 0 free, 100 walls,
    -1 unknown for a 0.5 m band outside the walls.
    """
    w, h = int(round(11.0 / resolution)), int(round(9.0 / resolution))
    info = GridInfo(resolution, w, h, -1.5, -1.5)
    data = np.full((h, w), -1, dtype=np.int8)
    xs = info.origin_x + (np.arange(w) + 0.5) * resolution
    ys = info.origin_y + (np.arange(h) + 0.5) * resolution
    x, y = np.meshgrid(xs, ys)

    def box(x0, y0, x1, y1):
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    inside = box(-1.0, -1.0, 9.0, 7.0)
    data[inside] = 0
    walls = inside & ~box(-0.9, -0.9, 8.9, 6.9)
    data[walls] = 100
    data[box(2.0, 4.0, 4.5, 4.3) | box(4.2, 2.5, 4.5, 4.3)] = 100   # L-shaped block
    data[(x - 6.5) ** 2 + (y - 1.5) ** 2 <= 0.3 ** 2] = 100          # pillar
    data[box(0.5, 0.5, 1.3, 1.0)] = 100                              # box
    data[box(7.0, 5.0, 8.9, 5.2)] = 100                              # partition from the east wall
    return OccupancyMap(data, info)


def simulate_scan(occupancy_map: OccupancyMap, pose, angles: np.ndarray, range_max: float,
                  rng: np.random.Generator | None = None, sigma: float = 0.01,
                  laser_offset=(0.0, 0.0)) -> np.ndarray:
    """Ranges [m] seen from a base pose (x, y, yaw) by a laser at laser_offset (no rotation).

    Ray cast in the occupied cells; +inf where nothing is hit within range_max (REP-117);
    Gaussian noise sigma [m] when rng is given.
    """
    x, y, yaw = pose
    lx = x + math.cos(yaw) * laser_offset[0] - math.sin(yaw) * laser_offset[1]
    ly = y + math.sin(yaw) * laser_offset[0] + math.cos(yaw) * laser_offset[1]
    r = raycast(occupancy_map.occupied, occupancy_map.info, lx, ly, yaw + angles, range_max)
    r = np.asarray(r, dtype=float)
    if rng is not None:
        r = r + sigma * rng.standard_normal(r.shape)
    r[r >= range_max - 1e-9] = np.inf
    return r
