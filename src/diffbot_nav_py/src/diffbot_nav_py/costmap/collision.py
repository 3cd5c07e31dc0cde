"""Footprint collision checks on a costmap for many poses at once (no ROS)."""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np

from .costmap2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from .footprint import outline_points

# outline samples per cell: at one per cell (upstream's line rasterisation) a diagonal edge can
# pass a lethal cell between two samples at consecutive poses 2.5 cm apart and leave a corner of
# it 2.2 cm inside the footprint at a pose judged free (1.2 cm into the robot with the default
# 1 cm padding); at two per cell 1.0 cm, which the padding covers (test_planning_lethal.py)
OUTLINE_SAMPLES_PER_CELL = 2


def footprint_cost(costmap: Costmap2D, footprint: np.ndarray, x, y, yaw) -> Tuple[np.ndarray, np.ndarray]:
    """(cost, collides) for poses (x, y, yaw) of any (same) shape, as base_local_planner's
    CostmapModel: the footprint **outline** is laid into the grid; a pose collides when an outline
    cell (outline sampled ``OUTLINE_SAMPLES_PER_CELL`` times per cell; upstream's line
    rasterisation: once) is lethal, unknown or off the map (a footprint of < 3 points: the centre cell, where
    inscribed also collides). ``cost`` is the highest outline cost (the centre cost if < 3 points).
    """
    info = costmap.info
    h, w = info.height, info.width
    flat = costmap.data.ravel()
    inv = 1.0 / info.resolution
    gx = (np.asarray(x, dtype=float) - info.origin_x) * inv
    gy = (np.asarray(y, dtype=float) - info.origin_y) * inv
    fp = np.asarray(footprint, dtype=float)
    if len(fp) < 3:
        ci, ri = np.floor(gx).astype(np.int64), np.floor(gy).astype(np.int64)
        inside = (ci >= 0) & (ci < w) & (ri >= 0) & (ri < h)
        cost = np.where(inside, flat[np.where(inside, ri * w + ci, 0)], NO_INFORMATION)
        return cost.astype(float), (cost >= INSCRIBED_INFLATED_OBSTACLE) | ~inside
    # float32 cell units; +1 then truncation = floor for everything >= -1 (the rest is off the map)
    outline = (outline_points(fp, info.resolution / OUTLINE_SAMPLES_PER_CELL) * inv).astype(np.float32)
    # the grid is framed by m >= 2·(outline radius + 2) cells of NO_INFORMATION, and centres are
    # clamped to within half that of the map: a clamped pose lies wholly off the map (all its
    # cells are the frame, as before), any other lands in the grid without clipping each point
    half = int(math.ceil(float(np.abs(outline).max(initial=0.0)) * math.sqrt(2.0))) + 2
    m = 2 * half
    shape = np.broadcast(gx, gy, np.asarray(yaw)).shape
    gx, gy = np.broadcast_to(gx, shape).ravel(), np.broadcast_to(gy, shape).ravel()
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), shape).ravel()
    nan = np.isnan(gx) | np.isnan(gy) | ~np.isfinite(yaw)
    if nan.any():                        # an undefined pose is off the map (as before: the frame)
        gx, gy, yaw = np.where(nan, -half, gx), np.where(nan, -half, gy), np.where(nan, 0.0, yaw)
    gx = np.minimum(np.maximum(gx, -half), w + half)     # = np.clip, without its overhead
    gy = np.minimum(np.maximum(gy, -half), h + half)
    cos = np.cos(yaw).astype(np.float32)
    sin = np.sin(yaw).astype(np.float32)
    ox, oy = outline[:, 0:1], outline[:, 1:2]
    # (outline points, poses) arrays: the same float32 operations as the pose-major layout,
    # but contiguous along the poses (several times faster, the max over points a row max)
    fx = ox * cos
    fx += gx.astype(np.float32) + 1.0
    fx -= oy * sin
    fy = ox * sin
    fy += gy.astype(np.float32) + 1.0
    fy += oy * cos
    framed = np.pad(costmap.data, m, constant_values=NO_INFORMATION).ravel()
    # truncation toward zero: (+1 padded) column t is map column t - 1, frame for t <= 0 or t > w
    idx = fy.astype(np.int32)
    idx *= w + 2 * m
    idx += fx.astype(np.int32)
    idx += (m - 1) * (w + 2 * m) + (m - 1)
    cost = np.take(framed, idx, mode="clip").max(0).reshape(shape)
    # lethal (254) or unknown (255) anywhere on the outline <=> the highest outline cost >= 254
    return cost.astype(float), cost >= LETHAL_OBSTACLE
