"""costmap_2d's inflation layer (no ROS), incremental as upstream's updateBounds/updateCosts.

The inflated cost of a cell depends only on its own value before inflation and on the lethal
cells within ``R = ceil(inflation_radius / resolution)`` cells of it. So after the first update
the layer keeps the grid it was given (before inflation) and the grid it produced; at the next
update it compares the new input with the kept one, and re-inflates only the bounding box of the
changed cells padded by R (the cells whose cost can change), computing the distance transform on
that box padded by R again (the lethal cells that can reach them). When a rolling window moves,
the kept grids move with it and the strips that entered, and the strip next to the edge that
left, count as changed. The result is bit-identical to re-inflating the whole grid (the test
compares them on random sequences of updates); ``incremental = False`` on the layer does that.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from diffbot_base.params import check_ranges, ranged

from .. import grid
from .costmap2d import (FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION,
                        Costmap2D, shift_grid)

Rect = Tuple[int, int, int, int]          # rows r0:r1, cols c0:c1 (half-open, may leave the grid)


@dataclass(frozen=True)
class InflationLayerConfig:
    enabled: bool = True
    inflation_radius: float = ranged(0.55, ge=0)     # m
    cost_scaling_factor: float = ranged(10.0, ge=0)  # 1/m
    inflate_unknown: bool = False

    def __post_init__(self) -> None:
        check_ranges(self)


def inflation_cost(distance: np.ndarray, inscribed_radius: float, cost_scaling_factor: float) -> np.ndarray:
    """costmap_2d computeCost for distances [m] to the nearest lethal cell (uint8).

    0 -> 254; <= inscribed -> 253; else floor(252·exp(-factor·(d - inscribed))).
    """
    d = np.asarray(distance, dtype=float)
    factor = np.exp(-cost_scaling_factor * (d - inscribed_radius))
    cost = np.floor((INSCRIBED_INFLATED_OBSTACLE - 1) * factor)
    cost = np.where(d <= inscribed_radius, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(d == 0, LETHAL_OBSTACLE, cost)
    return np.clip(cost, 0, 254).astype(np.uint8)


def inflate(data: np.ndarray, resolution: float, inscribed_radius: float,
            config: InflationLayerConfig) -> np.ndarray:
    """The grid ``data`` (costmap bytes before inflation) inflated, as a new array."""
    lethal = data == LETHAL_OBSTACLE
    if not lethal.any():
        return data.copy()
    # upstream inflates every cell within ceil(radius / resolution) cells of a lethal cell
    cell_radius = max(0.0, math.ceil(config.inflation_radius / resolution)) * resolution
    dist = grid.distance_field(lethal, resolution, max_dist=cell_radius + resolution)
    near = dist <= cell_radius + 1e-9
    cost = np.zeros(data.shape, dtype=np.uint8)
    cost[near] = inflation_cost(dist[near], inscribed_radius, config.cost_scaling_factor)
    unknown = data == NO_INFORMATION
    if config.inflate_unknown:
        take_unknown = unknown & (cost > FREE_SPACE)
    else:
        take_unknown = unknown & (cost >= INSCRIBED_INFLATED_OBSTACLE)
    new = np.maximum(data, cost)
    new[take_unknown] = cost[take_unknown]
    return new


def _area(r: Rect) -> int:
    return (r[1] - r[0]) * (r[3] - r[2])


def _union(a: Rect, b: Rect) -> Rect:
    return min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


def merge_rects(rects: List[Rect]) -> List[Rect]:
    """Rectangles merged wherever their union is no larger than the two apart (overlaps)."""
    rects = [r for r in rects if _area(r) > 0]
    merged = True
    while merged and len(rects) > 1:
        merged = False
        for i in range(len(rects)):
            for j in range(i + 1, len(rects)):
                u = _union(rects[i], rects[j])
                if _area(u) <= _area(rects[i]) + _area(rects[j]):
                    rects[i] = u
                    del rects[j]
                    merged = True
                    break
            if merged:
                break
    return rects


def _pad(r: Rect, pad: int, shape) -> Rect:
    return (max(r[0] - pad, 0), min(r[1] + pad, shape[0]), max(r[2] - pad, 0), min(r[3] + pad, shape[1]))


class InflationLayer:
    """Inflates lethal cells with the exponential decay, from a Euclidean distance transform,
    re-inflating only round what changed since the last update (module docstring)."""

    kind = "inflation"

    def __init__(self, name: str, config: InflationLayerConfig = InflationLayerConfig()) -> None:
        self.name = name
        self.config = config
        self.incremental = True           # False: re-inflate the whole grid at every update
        self.last_cells = 0               # cells re-inflated at the last update (statistics)
        self._before: Optional[np.ndarray] = None   # the last input (master before inflation)
        self._after: Optional[np.ndarray] = None    # ... and what it became
        self._info = None
        self._inscribed: Optional[float] = None

    def reset(self) -> None:
        self._before = self._after = self._info = None

    def _changed(self, master: Costmap2D, inscribed_radius: float) -> Optional[List[Rect]]:
        """Rectangles of cells whose input changed since the last update (the kept grids are
        moved along with a rolling window first); None when everything must be re-inflated."""
        old, new = self._info, master.info
        if (self._before is None or old is None or inscribed_radius != self._inscribed
                or old.resolution != new.resolution or old.shape != new.shape
                or old.origin_yaw != new.origin_yaw):
            return None
        h, w = new.shape
        rects: List[Rect] = []
        if (old.origin_x, old.origin_y) != (new.origin_x, new.origin_y):
            fx = (new.origin_x - old.origin_x) / new.resolution
            fy = (new.origin_y - old.origin_y) / new.resolution
            dx, dy = int(round(fx)), int(round(fy))
            if abs(fx - dx) > 1e-6 or abs(fy - dy) > 1e-6 or abs(dx) >= w or abs(dy) >= h:
                return None
            self._before = shift_grid(self._before, dx, dy, FREE_SPACE)
            self._after = shift_grid(self._after, dx, dy, FREE_SPACE)
            # cells that entered (changed: compared with nothing) and the cells just off the edge
            # that left (their lethal cells no longer inflate their neighbours)
            if dx:
                enter = (0, h, w - dx, w) if dx > 0 else (0, h, 0, -dx)
                left = (0, h, -dx, 0) if dx > 0 else (0, h, w, w - dx)
                rects += [enter, left]
                self._before[:, enter[2]:enter[3]] = master.data[:, enter[2]:enter[3]]
            if dy:
                enter = (h - dy, h, 0, w) if dy > 0 else (0, -dy, 0, w)
                left = (-dy, 0, 0, w) if dy > 0 else (h, h - dy, 0, w)
                rects += [enter, left]
                self._before[enter[0]:enter[1], :] = master.data[enter[0]:enter[1], :]
        changed = self._before != master.data
        rows = np.flatnonzero(changed.any(axis=1))
        if rows.size:
            cols = np.flatnonzero(changed.any(axis=0))
            rects.append((int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1))
        return rects

    def update_costs(self, master: Costmap2D, inscribed_radius: float = 0.0, **_) -> None:
        c = self.config
        if not c.enabled or master.data.size == 0:
            return
        res = master.resolution
        data = master.data
        rects = self._changed(master, inscribed_radius) if self.incremental else None
        if rects is not None:
            # R cells (+1 for safety): what a changed cell can reach; the distance transform
            # looks that far again
            reach = max(0, int(math.ceil(c.inflation_radius / res))) + 1
            inner = merge_rects([_pad(r, reach, data.shape) for r in rects])
            outer = [_pad(r, reach, data.shape) for r in inner]
            if sum(_area(r) for r in outer) >= data.size:
                rects = None
        if rects is None:
            out = inflate(data, res, inscribed_radius, c)
            self.last_cells = data.size
        else:
            out = self._after
            self.last_cells = 0
            for (r0, r1, c0, c1), (o0, o1, p0, p1) in zip(inner, outer):
                window = inflate(data[o0:o1, p0:p1], res, inscribed_radius, c)
                out[r0:r1, c0:c1] = window[r0 - o0:r1 - o0, c0 - p0:c1 - p0]
                self.last_cells += (o1 - o0) * (p1 - p0)
        if self.incremental:
            self._before = data.copy()
            self._after = out if out is not data else out.copy()
            self._info, self._inscribed = master.info, inscribed_radius
        master.data[...] = out
