"""Footprint collision checks on a costmap for many poses at once (no ROS)."""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np

from .costmap2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from .footprint import outline_points

# outline samples per cell for the collision test: at one per cell (upstream's line
# rasterisation) a diagonal edge can pass a lethal cell between two samples at consecutive poses
# 2.5 cm apart and leave a corner of it 2.2 cm inside the footprint at a pose judged free (1.2 cm
# into the robot with the default 1 cm padding); at two per cell 1.0 cm, which the padding covers
# (test_planning_lethal.py). The finer samples are looked up only for poses near a lethal cell.
OUTLINE_SAMPLES_PER_CELL = 2


def footprint_cost(costmap: Costmap2D, footprint: np.ndarray, x, y, yaw) -> Tuple[np.ndarray, np.ndarray]:
    """(cost, collides) for poses (x, y, yaw) of any (same) shape, as base_local_planner's
    CostmapModel: the footprint **outline** is laid into the grid; a pose collides when an outline
    cell (outline sampled ``OUTLINE_SAMPLES_PER_CELL`` times per cell; upstream's line
    rasterisation: once) is lethal, unknown or off the map (a footprint of < 3 points: the centre cell, where
    inscribed also collides). ``cost`` is the highest outline cost at the once-per-cell samples
    (upstream's), or the colliding cost (>= 254) where only a finer sample collides (the centre
    cost if < 3 points).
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
    outline, extra = _outlines(fp, info.resolution)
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
    framed = np.pad(costmap.data, m, constant_values=NO_INFORMATION).ravel()
    cost = _outline_max(framed, w, m, outline, gx, gy, yaw)
    hit = cost >= LETHAL_OBSTACLE
    if OUTLINE_SAMPLES_PER_CELL > 1:
        # the finer samples between the once-per-cell ones decide collisions only. A finer sample
        # in a lethal/unknown cell has its neighbouring coarse samples (< 1/2 cell away) in that
        # cell or one of its 8 neighbours, whose cost is at least ``near`` (the lowest cost next
        # to a lethal or unknown cell: 253 with an inflation layer): only poses whose coarse
        # maximum reaches it, or that come within a cell of the map's edge, need the finer look
        near = _lowest_cost_beside_lethal(costmap.data)
        edge = half + 1
        look = ~hit & ((cost >= near) | (gx < edge) | (gy < edge) | (gx > w - edge) | (gy > h - edge))
        if look.any():
            idx = np.flatnonzero(look)
            fine = _outline_max(framed, w, m, extra, gx[idx], gy[idx], yaw[idx])
            cost[idx] = np.maximum(cost[idx], np.where(fine >= LETHAL_OBSTACLE, fine, 0))
            hit[idx] |= fine >= LETHAL_OBSTACLE
    # lethal (254) or unknown (255) anywhere on the outline <=> the highest outline cost >= 254
    return cost.reshape(shape).astype(float), hit.reshape(shape)


_OUTLINES: dict = {}


def _outlines(footprint: np.ndarray, resolution: float) -> Tuple[np.ndarray, np.ndarray]:
    """(once-per-cell outline points, the finer points between them) in float32 cell units for
    footprint_cost, kept per (footprint, resolution): a control cycle asks for the same ones
    several times. Read-only arrays."""
    key = (footprint.tobytes(), footprint.shape, float(resolution))
    got = _OUTLINES.get(key)
    if got is None:
        inv = 1.0 / resolution
        coarse = outline_points(footprint, resolution)
        outline = (coarse * inv).astype(np.float32)
        k = OUTLINE_SAMPLES_PER_CELL
        nxt = np.roll(coarse, -1, axis=0)
        t = (np.arange(1, k) / k)[:, None, None]
        extra = ((coarse[None] + t * (nxt - coarse)[None]).reshape(-1, 2) * inv).astype(np.float32)
        for a in (outline, extra):
            a.setflags(write=False)
        if len(_OUTLINES) > 16:
            _OUTLINES.clear()
        got = _OUTLINES[key] = (outline, extra)
    return got


def _lowest_cost_beside_lethal(data: np.ndarray) -> int:
    """The lowest cost of a cell that is not lethal/unknown and has a lethal/unknown 8-neighbour
    (256 when there is none)."""
    bad = data >= LETHAL_OBSTACLE
    if not bad.any():
        return 256
    # the 8-neighbourhood as a 3 x 3 dilation, one row pass and one column pass
    rows = bad.copy()
    rows[1:, :] |= bad[:-1, :]
    rows[:-1, :] |= bad[1:, :]
    beside = rows.copy()
    beside[:, 1:] |= rows[:, :-1]
    beside[:, :-1] |= rows[:, 1:]
    beside &= ~bad
    return int(data[beside].min()) if beside.any() else 256


# elements (outline points x poses) per block of _outline_max: its temporaries (float32/int32,
# 64 KB each) stay in the core's cache; one pass over all poses at once went to memory for each
# of its ten operations and took 3-5 times longer (the same operations, the same result)
_OUTLINE_BLOCK = 16384


def _outline_max(framed: np.ndarray, w: int, m: int, outline: np.ndarray, gx, gy, yaw) -> np.ndarray:
    """Highest framed-grid value under the outline points (cell units, float32) at each pose."""
    cos = np.cos(yaw).astype(np.float32)
    sin = np.sin(yaw).astype(np.float32)
    gxf = gx.astype(np.float32)
    gxf += 1.0
    gyf = gy.astype(np.float32)
    gyf += 1.0
    ox, oy = outline[:, 0:1], outline[:, 1:2]
    stride = w + 2 * m
    offset = (m - 1) * stride + (m - 1)
    n, k = len(gxf), len(outline)
    out = np.empty(n, dtype=framed.dtype)
    if n == 0 or k == 0:
        return np.zeros(n, dtype=framed.dtype) if k == 0 else out
    block = max(1, min(n, _OUTLINE_BLOCK // k))
    fx = np.empty((k, block), dtype=np.float32)
    fy = np.empty_like(fx)
    tmp = np.empty_like(fx)
    ix = np.empty((k, block), dtype=np.int32)
    iy = np.empty_like(ix)
    vals = np.empty((k, block), dtype=framed.dtype)
    # (outline points, poses) blocks: contiguous along the poses, the max over points a row max
    for a in range(0, n, block):
        b = min(a + block, n)
        c = b - a
        bx, by, bt, bix, biy, bv = fx[:, :c], fy[:, :c], tmp[:, :c], ix[:, :c], iy[:, :c], vals[:, :c]
        cs, sn = cos[a:b], sin[a:b]
        np.multiply(ox, cs, out=bx)          # x = ox·cos + (gx + 1) - oy·sin  (float32)
        bx += gxf[a:b]
        np.multiply(oy, sn, out=bt)
        bx -= bt
        np.multiply(ox, sn, out=by)          # y = ox·sin + (gy + 1) + oy·cos
        by += gyf[a:b]
        np.multiply(oy, cs, out=bt)
        by += bt
        # truncation toward zero: (+1 padded) column t is map column t - 1, frame for t <= 0 or t > w
        biy[...] = by
        biy *= stride
        bix[...] = bx
        biy += bix
        biy += offset
        np.take(framed, biy, mode="clip", out=bv)
        bv.max(0, out=out[a:b])
    return out
