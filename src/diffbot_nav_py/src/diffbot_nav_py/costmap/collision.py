"""Footprint collision checks on a costmap for many poses at once (no ROS)."""
from __future__ import annotations

from typing import Tuple

import numpy as np

from .costmap2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from .footprint import outline_points


def footprint_cost(costmap: Costmap2D, footprint: np.ndarray, x, y, yaw) -> Tuple[np.ndarray, np.ndarray]:
    """(cost, collides) for poses (x, y, yaw) of any (same) shape, as base_local_planner's
    CostmapModel: the footprint **outline** is laid into the grid; a pose collides when an outline
    cell (outline sampled every cell, like upstream's line rasterisation) is lethal, unknown or off the map (a footprint of < 3 points: the centre cell, where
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
    outline = (outline_points(fp, info.resolution) * inv).astype(np.float32)
    yaw = np.asarray(yaw, dtype=float)
    cos = np.cos(yaw).astype(np.float32)[..., None]
    sin = np.sin(yaw).astype(np.float32)[..., None]
    fx = (gx.astype(np.float32) + 1.0)[..., None] + cos * outline[:, 0] - sin * outline[:, 1]
    fy = (gy.astype(np.float32) + 1.0)[..., None] + sin * outline[:, 0] + cos * outline[:, 1]
    # gather from the grid framed by one row/column of NO_INFORMATION: coordinates clipped into
    # the frame land on it when they are off the map (fx, fy < 0 truncate to 0 = the frame too)
    padded = np.pad(costmap.data, 1, constant_values=NO_INFORMATION).ravel()
    oc = np.clip(fx.astype(np.int32), 0, w + 1)
    orr = np.clip(fy.astype(np.int32), 0, h + 1)
    ocost = padded[orr * (w + 2) + oc]
    collides = ((ocost == LETHAL_OBSTACLE) | (ocost == NO_INFORMATION)).any(-1)
    return ocost.max(-1).astype(float), collides
