"""Grid geometry shared by every map user: indexing, ray casting, ray tracing, distance fields.

Pure numpy/scipy, no ROS. A grid is a numpy array of shape (height, width) indexed
``[row, col]`` = ``[y, x]``, with row 0 at ``origin_y`` — the nav_msgs/OccupancyGrid data
reshaped, as map_server produces it (the image's top row is the grid's last row).
World coordinates are metres in the grid's frame; ``origin_yaw`` is carried along but, as in
the ROS navigation stack, not used for indexing.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class GridInfo:
    """Placement of a grid in the world (nav_msgs/MapMetaData without the load time)."""

    resolution: float        # cell edge [m], > 0
    width: int               # cells along x
    height: int              # cells along y
    origin_x: float = 0.0    # world x of the lower-left corner of cell (0, 0) [m]
    origin_y: float = 0.0    # world y of that corner [m]
    origin_yaw: float = 0.0  # carried, not used for indexing [rad]

    def __post_init__(self) -> None:
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"grid resolution must be > 0, got {self.resolution!r}")
        if int(self.width) != self.width or int(self.height) != self.height or self.width < 0 or self.height < 0:
            raise ValueError(f"grid size must be non-negative integers, got {self.width!r} x {self.height!r}")
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    @property
    def shape(self) -> Tuple[int, int]:
        """(height, width): the numpy shape of a grid with this placement."""
        return self.height, self.width

    @property
    def size_x(self) -> float:
        """Extent along x [m]."""
        return self.width * self.resolution

    @property
    def size_y(self) -> float:
        """Extent along y [m]."""
        return self.height * self.resolution

    def world_to_cell(self, x, y):
        """Cell (col, row) containing world point(s) (x, y); int arrays, possibly out of bounds."""
        col = np.floor((np.asarray(x, dtype=float) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, dtype=float) - self.origin_y) / self.resolution).astype(np.int64)
        return col, row

    def cell_to_world(self, col, row):
        """World (x, y) of the centre of cell(s) (col, row)."""
        x = self.origin_x + (np.asarray(col, dtype=float) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row, dtype=float) + 0.5) * self.resolution
        return x, y

    def in_bounds(self, col, row):
        """True where (col, row) is a cell of the grid."""
        col, row = np.asarray(col), np.asarray(row)
        return (col >= 0) & (col < self.width) & (row >= 0) & (row < self.height)

    def index(self, col, row):
        """Flat OccupancyGrid index col + row * width (no bounds check)."""
        return np.asarray(col) + np.asarray(row) * self.width


def _dda_setup(info: GridInfo, x, y, dx, dy):
    """Common set-up of the Amanatides–Woo traversal for rays (x, y) + t·(dx, dy), |d| = 1."""
    res = info.resolution
    col, row = info.world_to_cell(x, y)
    step_c = np.where(dx > 0, 1, -1).astype(np.int64)
    step_r = np.where(dy > 0, 1, -1).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        next_x = info.origin_x + (col + (dx > 0)) * res
        next_y = info.origin_y + (row + (dy > 0)) * res
        t_max_c = np.where(dx != 0, (next_x - x) / dx, np.inf)
        t_max_r = np.where(dy != 0, (next_y - y) / dy, np.inf)
        t_delta_c = np.where(dx != 0, res / np.abs(dx), np.inf)
        t_delta_r = np.where(dy != 0, res / np.abs(dy), np.inf)
    return col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r


def raycast(occupied: np.ndarray, info: GridInfo, x, y, angles, max_range: float,
            edge_hits: bool = False) -> np.ndarray:
    """Distance [m] from (x, y) along each angle [rad] to the first blocking cell.

    ``occupied`` is a bool grid of shape ``info.shape`` (pass ``grid == 100``, or include unknown
    cells, as the caller needs). x, y and angles broadcast together (e.g. poses (N, 1) against
    beam angles (1, B)); the result has the broadcast shape. The distance is where the ray
    enters the blocking cell (0 when it starts inside one). A ray that meets nothing within
    ``max_range`` returns ``max_range``; a ray that leaves the grid returns ``max_range``, or the
    distance at which it leaves when ``edge_hits`` is true (upstream amcl's map_calc_range).
    Vectorised Amanatides–Woo traversal: one numpy step per cell boundary crossed.
    """
    if occupied.shape != info.shape:
        raise ValueError(f"grid shape {occupied.shape} does not match info {info.shape}")
    x, y, angles = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(angles, float))
    shape = x.shape
    x, y, a = x.ravel(), y.ravel(), angles.ravel()
    dx, dy = np.cos(a), np.sin(a)
    col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r = _dda_setup(info, x, y, dx, dy)
    ranges = np.full(x.shape, float(max_range))
    inside = info.in_bounds(col, row)
    start_hit = np.zeros(x.shape, dtype=bool)
    start_hit[inside] = occupied[row[inside], col[inside]]
    ranges[start_hit] = 0.0
    if edge_hits:
        ranges[~inside] = 0.0
    active = np.flatnonzero(inside & ~start_hit)
    col, row = col[active], row[active]
    step_c, step_r = step_c[active], step_r[active]
    t_max_c, t_max_r = t_max_c[active], t_max_r[active]
    t_delta_c, t_delta_r = t_delta_c[active], t_delta_r[active]
    while active.size:
        along_c = t_max_c < t_max_r
        t = np.where(along_c, t_max_c, t_max_r)
        col = col + np.where(along_c, step_c, 0)
        row = row + np.where(along_c, 0, step_r)
        t_max_c = t_max_c + np.where(along_c, t_delta_c, 0.0)
        t_max_r = t_max_r + np.where(along_c, 0.0, t_delta_r)
        beyond = t >= max_range
        out = ~info.in_bounds(col, row) & ~beyond
        hit = np.zeros(active.shape, dtype=bool)
        ok = ~beyond & ~out
        hit[ok] = occupied[row[ok], col[ok]]
        ranges[active[hit]] = t[hit]
        if edge_hits:
            ranges[active[out]] = np.minimum(t[out], max_range)
        keep = ok & ~hit
        active, col, row = active[keep], col[keep], row[keep]
        step_c, step_r = step_c[keep], step_r[keep]
        t_max_c, t_max_r = t_max_c[keep], t_max_r[keep]
        t_delta_c, t_delta_r = t_delta_c[keep], t_delta_r[keep]
    return ranges.reshape(shape)


def trace_rays(info: GridInfo, x0, y0, x1, y1) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells crossed by the segments (x0, y0) → (x1, y1), the end cell excluded.

    Returns ``(cols, rows, ray_index)``: one entry per (segment, cell) pair inside the grid, in
    order along each segment, ``ray_index`` naming the segment (index into the broadcast,
    flattened inputs). The start cell is included unless it is the end cell. This is what free
    space updates and costmap clearing need: every cell the beam passed through before its hit.
    """
    x0, y0, x1, y1 = (np.asarray(v, float).ravel() for v in np.broadcast_arrays(x0, y0, x1, y1))
    ddx, ddy = x1 - x0, y1 - y0
    length = np.hypot(ddx, ddy)
    with np.errstate(divide="ignore", invalid="ignore"):
        dx = np.where(length > 0, ddx / length, 1.0)
        dy = np.where(length > 0, ddy / length, 0.0)
    col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r = _dda_setup(info, x0, y0, dx, dy)
    end_c, end_r = info.world_to_cell(x1, y1)
    ray = np.arange(x0.size)
    # a segment crosses at most |d cols| + |d rows| boundaries; stop there even if rounding differs
    remaining = np.abs(end_c - col) + np.abs(end_r - row)
    out_c, out_r, out_i = [], [], []
    active = remaining > 0
    while True:
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        c, r = col[idx], row[idx]
        inb = info.in_bounds(c, r)
        out_c.append(c[inb])
        out_r.append(r[inb])
        out_i.append(ray[idx][inb])
        along_c = t_max_c[idx] < t_max_r[idx]
        col[idx] = c + np.where(along_c, step_c[idx], 0)
        row[idx] = r + np.where(along_c, 0, step_r[idx])
        t_max_c[idx] += np.where(along_c, t_delta_c[idx], 0.0)
        t_max_r[idx] += np.where(along_c, 0.0, t_delta_r[idx])
        remaining[idx] -= 1
        active[idx] = (remaining[idx] > 0) & ~((col[idx] == end_c[idx]) & (row[idx] == end_r[idx]))
    if not out_c:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy(), empty.copy()
    cols, rows, rays = np.concatenate(out_c), np.concatenate(out_r), np.concatenate(out_i)
    order = np.argsort(rays, kind="stable")
    return cols[order], rows[order], rays[order]


def distance_field(occupied: np.ndarray, resolution: float, max_dist: float | None = None) -> np.ndarray:
    """Euclidean distance [m] from each cell centre to the nearest occupied cell centre.

    Occupied cells are 0. With no occupied cell at all every distance is ``max_dist`` (or inf).
    ``max_dist`` clips the result (amcl's laser_likelihood_max_dist, the inflation radius).
    """
    occupied = np.asarray(occupied, dtype=bool)
    if not occupied.any():
        return np.full(occupied.shape, np.inf if max_dist is None else float(max_dist))
    dist = ndimage.distance_transform_edt(~occupied) * resolution
    if max_dist is not None:
        np.minimum(dist, max_dist, out=dist)
    return dist
