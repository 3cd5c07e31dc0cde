"""The map as the auto-localiser reads it: what stops a view, how far each cell is from a wall,
the 360 deg views predicted on a lattice of its free space (cached per map). No ROS.

One :class:`LocalizerMap` per :class:`.auto_localizer.AutoLocalizer`; the distance grids are
computed on first use, the predicted views once per map and lattice for every localiser in the
process (the node starts a new localiser per request, the battery one per start).
"""
from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from scipy import ndimage

from ..grid import distance_field, raycast
from ..mapio import OccupancyMap

_VIEWS: "OrderedDict" = OrderedDict()        # the maps' predicted views (see LocalizerMap.views)


def wall_surface(occupied: np.ndarray) -> np.ndarray:
    """The occupied cells that touch (8-neighbourhood) a cell that is not occupied: where a ray
    can stop. The search's likelihood field is built on these (:func:`.auto_localizer.map_search`):
    a reading lies on a surface, so a reading inside a solid wall mass is as far from what a ray
    could have hit as its depth beyond the surface, not a perfect fit. Beyond the map's edge
    counts as occupied: solid mass that reaches the edge has no surface there."""
    occupied = np.asarray(occupied, dtype=bool)
    inner = ndimage.binary_erosion(occupied, structure=np.ones((3, 3), dtype=bool), border_value=1)
    return occupied & ~inner


class LocalizerMap:
    """An :class:`OccupancyMap` with the grids the localiser's checks read."""

    def __init__(self, occupancy_map: OccupancyMap) -> None:
        self.map = occupancy_map
        self.info = occupancy_map.info
        self.blocking = ~occupancy_map.free         # what a predicted view stops at
        self._clearance_grid = None                 # distance to the nearest non-free cell [m]
        self._wall_depth = None                     # in occupied cells: distance to the nearest free one

    def clearance(self) -> np.ndarray:
        """Per cell: the distance [m] to the nearest non-free cell (0 in one)."""
        if self._clearance_grid is None:
            self._clearance_grid = distance_field(~self.map.free, self.info.resolution)
        return self._clearance_grid

    def wall_depth(self) -> np.ndarray:
        """Per occupied cell: the distance [m] to the nearest free cell (0 elsewhere)."""
        if self._wall_depth is None:
            self._wall_depth = np.where(self.map.occupied, distance_field(self.map.free, self.info.resolution), 0.0)
        return self._wall_depth

    def clearance_at(self, x, y):
        """The clearance [m] at world points (x, y) (arrays), and whether each is on the map."""
        col, row = self.info.world_to_cell(x, y)
        inside = self.info.in_bounds(col, row)
        out = np.zeros(np.shape(col))
        out[inside] = self.clearance()[row[inside], col[inside]]
        return out, inside

    def raycast(self, x, y, angles, max_range: float) -> np.ndarray:
        """Predicted ranges [m] from (x, y) along ``angles`` (map frame), stopping at non-free cells."""
        return raycast(self.blocking, self.info, x, y, angles, max_range)

    def need(self, x: float, y: float, need: float, dist: np.ndarray, floor: float) -> np.ndarray:
        """The clearance [m] a leg or route must keep at ``dist`` [m] from the robot at (x, y) under
        one hypothesis: ``need``, but within 0.5 m of the robot no more than the robot has there
        now less 2 cm (never below ``floor``, the config's ``plan_clearance``), so that a
        hypothesis that puts the robot near a wall lets it drive away from the wall rather than
        forbid every move."""
        col, row = self.info.world_to_cell(x, y)
        now = float(self.clearance()[row, col]) if self.info.in_bounds(col, row) else 0.0
        here = min(need, max(floor, now - 0.02))
        return np.where(np.asarray(dist) <= 0.5, here, need)

    def views(self, lattice_step: float, beams: int, max_range: float):
        """The map's predicted 360 deg views on a lattice of ``lattice_step`` cells: (lattice
        (rows, cols) -> view index or -1 off the free space, views (L, beams) [m] with beam
        m at heading 2 pi m / beams in the map, the lattice step [m]). Cached per map."""
        info = self.info
        key = (hash(self.map.free.tobytes()), info.resolution, info.width, info.height, info.origin_x,
               info.origin_y, lattice_step, beams, max_range)
        hit = _VIEWS.get(key)
        if hit is not None:
            return hit
        step = lattice_step
        lw = int(math.ceil(info.size_x / step))
        lh = int(math.ceil(info.size_y / step))
        cx = info.origin_x + (np.arange(lw) + 0.5) * step
        cy = info.origin_y + (np.arange(lh) + 0.5) * step
        gx, gy = np.meshgrid(cx, cy)
        col, row = info.world_to_cell(gx, gy)
        inside = info.in_bounds(col, row)
        ok = np.zeros(gx.shape, dtype=bool)
        ok[inside] = self.map.free[row[inside], col[inside]]
        lattice = np.full(gx.shape, -1, dtype=np.int64)
        lattice[ok] = np.arange(int(ok.sum()))
        headings = np.arange(beams) * 2.0 * math.pi / beams
        views = self.raycast(gx[ok][:, None], gy[ok][:, None], headings[None, :], max_range)
        out = (lattice, views, step)
        _VIEWS[key] = out
        while len(_VIEWS) > 4:
            _VIEWS.popitem(last=False)
        return out
