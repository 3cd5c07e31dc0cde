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

from diffbot_base.geometry import wrap_angle
from diffbot_base.params import check_ranges, param_error, ranged


@dataclass(frozen=True)
class GridInfo:
    """Placement of a grid in the world (nav_msgs/MapMetaData without the load time)."""

    resolution: float = ranged(gt=0, finite=True)  # cell edge [m]
    width: int = ranged(ge=0)                      # cells along x
    height: int = ranged(ge=0)                     # cells along y
    origin_x: float = 0.0    # world x of the lower-left corner of cell (0, 0) [m]
    origin_y: float = 0.0    # world y of that corner [m]
    origin_yaw: float = 0.0  # carried, not used for indexing [rad]

    def __post_init__(self) -> None:
        check_ranges(self)
        for name in ("width", "height"):
            value = getattr(self, name)
            if int(value) != value:
                raise param_error(name, "an integer (the grid size in cells)", value)
            object.__setattr__(self, name, int(value))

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


def raycast_from(occupied: np.ndarray, info: GridInfo, x: float, y: float, angles,
                 max_range: float, edge_hits: bool = False) -> np.ndarray:
    """:func:`raycast` for many rays from ONE origin (x, y) [m] (a sensor): same semantics.

    Instead of stepping cell by cell (one numpy pass per cell boundary, slow when few rays go
    far), every ray is slab-tested at once against the occupied cells that border free space
    within ``max_range``; the nearest entry wins. Cost ~ rays x border cells in range, which
    for a scan or a camera row is a few hundred thousand cheap operations. Grazing contacts
    (a ray exactly along a cell edge) do not count as hits.
    """
    if occupied.shape != info.shape:
        raise ValueError(f"grid shape {occupied.shape} does not match info {info.shape}")
    angles = np.asarray(angles, dtype=float)
    shape = angles.shape
    a = angles.ravel()
    x, y, max_range = float(x), float(y), float(max_range)
    col, row = info.world_to_cell(x, y)
    col, row = int(col), int(row)
    if not info.in_bounds(col, row):
        return np.full(shape, 0.0 if edge_hits else max_range)
    if occupied[row, col]:
        return np.zeros(shape)
    res = info.resolution
    reach = int(np.ceil(max_range / res)) + 1
    c0, c1 = max(col - reach, 0), min(col + reach + 1, info.width)
    r0, r1 = max(row - reach, 0), min(row + reach + 1, info.height)
    # the window plus a one-cell rim (outside the grid counts as blocked: no free neighbour there)
    padded = np.ones((r1 - r0 + 2, c1 - c0 + 2), dtype=bool)
    pr0, pr1 = max(r0 - 1, 0), min(r1 + 1, info.height)
    pc0, pc1 = max(c0 - 1, 0), min(c1 + 1, info.width)
    padded[pr0 - r0 + 1:pr1 - r0 + 1, pc0 - c0 + 1:pc1 - c0 + 1] = occupied[pr0:pr1, pc0:pc1]
    core = padded[1:-1, 1:-1]
    border = core & ~(padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:])
    rows, cols = np.nonzero(border)
    x0 = info.origin_x + (cols + c0) * res - x          # cell corners relative to the origin
    y0 = info.origin_y + (rows + r0) * res - y
    near_enough = np.hypot(np.maximum(np.maximum(x0, -(x0 + res)), 0.0),
                           np.maximum(np.maximum(y0, -(y0 + res)), 0.0)) < max_range
    x0, y0 = x0[near_enough], y0[near_enough]
    dx, dy = np.cos(a), np.sin(a)
    if a.size and x0.size:
        # keep only cells whose angular extent meets the rays' (a camera sees a sixth of them)
        mid = np.arctan2(dy.mean(), dx.mean()) if np.hypot(dx.mean(), dy.mean()) > 1e-6 else 0.0
        spread = np.abs(wrap_angle(a - mid)).max()
        if spread < 0.9 * np.pi:
            cx, cy = x0 + 0.5 * res, y0 + 0.5 * res
            dist = np.hypot(cx, cy)
            half = np.where(dist > res, np.arcsin(np.minimum(1.0, 0.7072 * res / np.maximum(dist, 1e-12))), np.pi)
            off = np.abs(wrap_angle(np.arctan2(cy, cx) - mid))
            keep = off <= spread + half + 1e-9
            x0, y0 = x0[keep], y0[keep]
    ranges = np.full(a.shape, max_range)
    if x0.size:
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_x = np.where(dx != 0, 1.0 / dx, np.inf)
            inv_y = np.where(dy != 0, 1.0 / dy, np.inf)
        chunk = max(1, 2_000_000 // x0.size)
        for start in range(0, a.size, chunk):
            sl = slice(start, start + chunk)
            ix, iy = inv_x[sl, None], inv_y[sl, None]
            with np.errstate(invalid="ignore"):
                tx1, tx2 = x0[None] * ix, (x0[None] + res) * ix
                ty1, ty2 = y0[None] * iy, (y0[None] + res) * iy
                # a ray parallel to an axis is inside that slab for all t, or never
                tx_lo = np.where(dx[sl, None] == 0, np.where((x0 < 0) & (x0 + res > 0), -np.inf, np.inf), np.minimum(tx1, tx2))
                tx_hi = np.where(dx[sl, None] == 0, np.where((x0 < 0) & (x0 + res > 0), np.inf, -np.inf), np.maximum(tx1, tx2))
                ty_lo = np.where(dy[sl, None] == 0, np.where((y0 < 0) & (y0 + res > 0), -np.inf, np.inf), np.minimum(ty1, ty2))
                ty_hi = np.where(dy[sl, None] == 0, np.where((y0 < 0) & (y0 + res > 0), np.inf, -np.inf), np.maximum(ty1, ty2))
            near = np.maximum(tx_lo, ty_lo)
            far = np.minimum(tx_hi, ty_hi)
            hit = (near < far) & (far > 0)
            ranges[sl] = np.minimum(ranges[sl], np.where(hit, np.maximum(near, 0.0), np.inf).min(axis=1))
    if edge_hits:
        with np.errstate(divide="ignore", invalid="ignore"):
            ex = np.where(dx > 0, (info.origin_x + info.size_x - x) / dx,
                          np.where(dx < 0, (info.origin_x - x) / dx, np.inf))
            ey = np.where(dy > 0, (info.origin_y + info.size_y - y) / dy,
                          np.where(dy < 0, (info.origin_y - y) / dy, np.inf))
        ranges = np.minimum(ranges, np.minimum(ex, ey))
    return np.minimum(ranges, max_range).reshape(shape)


def segment_setup(info: GridInfo, x0, y0, x1, y1):
    """The traversal set-up of segments (x0, y0) -> (x1, y1), broadcast and flattened:
    ``(x0, dda, end_c, end_r, remaining)`` with ``dda`` the eight arrays of :func:`_dda_setup`
    (col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r), the end cells, and the
    number of cell boundaries each segment crosses at most (|d cols| + |d rows|: a traversal
    stops there even if rounding differs)."""
    x0, y0, x1, y1 = (np.asarray(v, float).ravel() for v in np.broadcast_arrays(x0, y0, x1, y1))
    ddx, ddy = x1 - x0, y1 - y0
    length = np.hypot(ddx, ddy)
    with np.errstate(divide="ignore", invalid="ignore"):
        dx = np.where(length > 0, ddx / length, 1.0)
        dy = np.where(length > 0, ddy / length, 0.0)
    dda = _dda_setup(info, x0, y0, dx, dy)
    end_c, end_r = info.world_to_cell(x1, y1)
    remaining = np.abs(end_c - dda[0]) + np.abs(end_r - dda[1])
    return x0, dda, end_c, end_r, remaining


def trace_rays(info: GridInfo, x0, y0, x1, y1) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells crossed by the segments (x0, y0) → (x1, y1), the end cell excluded.

    Returns ``(cols, rows, ray_index)``: one entry per (segment, cell) pair inside the grid, in
    order along each segment, ``ray_index`` naming the segment (index into the broadcast,
    flattened inputs). The start cell is included unless it is the end cell. This is what free
    space updates and costmap clearing need: every cell the beam passed through before its hit.
    """
    x0, (col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r), end_c, end_r, remaining = \
        segment_setup(info, x0, y0, x1, y1)
    # the traversal of each chunk of rays as a merge of its column and row crossings
    # (_dda_cells); chunks of rays keep its (ray, step) tables small
    n = x0.size
    steps = int(remaining.max(initial=0))
    chunk = max(1, (1 << 16) // max(steps, 1))      # rays per chunk: tables of <= 64k cells
    out = []
    for a in range(0, n, chunk):
        s = slice(a, min(a + chunk, n))
        out.append(_dda_cells(info, col[s], row[s], step_c[s], step_r[s], t_max_c[s], t_max_r[s],
                              t_delta_c[s], t_delta_r[s], end_c[s], end_r[s], remaining[s], a))
    if not out:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy(), empty.copy()
    return tuple(np.concatenate(parts) for parts in zip(*out))


def _dda_cells(info, col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r,
               end_c, end_r, remaining, first_ray):
    """trace_rays' traversal for one chunk of rays: (cols, rows, ray_index) in ray order.

    The step loop (:func:`_dda_cells_loop`) takes, at each step, a column step when the next
    column crossing comes first (``t_max_c < t_max_r``), else a row step, and adds
    ``t_delta`` to the crossing it took. Its choices are the merge of each ray's column
    crossings and row crossings in time order, ties to the row: here the crossings are made as
    running sums (``np.add.accumulate`` adds in sequence, as the loop's ``+=``) and merged by one
    stable sort per ray, so the cells are the loop's, without a numpy pass per step. A ray stops,
    as there, after ``remaining`` steps or on reaching its end cell, which is not included.
    """
    n = col.size
    steps = int(remaining.max(initial=0))
    if n == 0 or steps == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy(), empty.copy()
    if (np.isnan(t_max_c).any() or np.isnan(t_max_r).any() or np.isnan(t_delta_c).any()
            or np.isnan(t_delta_r).any()):
        # NaN compares false in the loop (a row step) but sorts last: the loop decides
        return _dda_cells_loop(info, col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c,
                               t_delta_r, end_c, end_r, remaining, first_ray)
    # crossing times: [row crossings..., column crossings...] per ray; a stable sort puts a row
    # crossing before a column crossing at the same time (the loop's tie rule)
    times = np.empty((n, 2 * steps))
    times[:, 0] = t_max_r
    times[:, 1:steps] = t_delta_r[:, None]
    times[:, steps] = t_max_c
    times[:, steps + 1:] = t_delta_c[:, None]
    np.add.accumulate(times[:, :steps], axis=1, out=times[:, :steps])
    np.add.accumulate(times[:, steps:], axis=1, out=times[:, steps:])
    order = np.argsort(times, axis=1, kind="stable")[:, :steps]
    along_c = order >= steps                      # the first `steps` choices: column steps
    n_c = np.cumsum(along_c, axis=1)
    n_r = np.arange(1, steps + 1)[None, :] - n_c
    cols = np.empty((n, steps + 1), dtype=np.int64)   # the cell before each step, and after the last
    rows = np.empty((n, steps + 1), dtype=np.int64)
    cols[:, 0], rows[:, 0] = col, row
    cols[:, 1:] = col[:, None] + step_c[:, None] * n_c
    rows[:, 1:] = row[:, None] + step_r[:, None] * n_r
    # steps taken: up to `remaining`, or to the first step that reaches the end cell
    at_end = (cols[:, 1:] == end_c[:, None]) & (rows[:, 1:] == end_r[:, None])
    reach = np.where(at_end.any(axis=1), np.argmax(at_end, axis=1) + 1, steps)
    taken = np.minimum(remaining, reach)
    seen = np.arange(steps)[None, :] < taken[:, None]   # (ray, step): ray by ray, steps in order
    cols, rows = cols[:, :steps][seen], rows[:, :steps][seen]
    rays = np.nonzero(seen)[0] + first_ray
    inb = info.in_bounds(cols, rows)
    return cols[inb], rows[inb], rays[inb]


def _dda_cells_loop(info, col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r,
                    end_c, end_r, remaining, first_ray):
    """trace_rays' traversal for one chunk of rays: (cols, rows, ray_index) in ray order."""
    col, row, t_max_c, t_max_r, remaining = col.copy(), row.copy(), t_max_c.copy(), t_max_r.copy(), remaining.copy()
    active = remaining > 0
    steps = int(remaining.max(initial=0))
    cells_c = np.empty((steps, col.size), dtype=np.int64)
    cells_r = np.empty((steps, col.size), dtype=np.int64)
    seen = np.zeros((steps, col.size), dtype=bool)
    k = 0
    while k < steps and active.any():
        cells_c[k], cells_r[k], seen[k] = col, row, active
        along_c = t_max_c < t_max_r
        on_c = along_c & active
        on_r = active & ~along_c
        col += step_c * on_c
        row += step_r * on_r
        t_max_c += np.where(on_c, t_delta_c, 0.0)
        t_max_r += np.where(on_r, t_delta_r, 0.0)
        remaining -= active
        active &= (remaining > 0) & ((col != end_c) | (row != end_r))
        k += 1
    seen = seen[:k].T                      # (ray, step): read out ray by ray, steps in order
    cols, rows = cells_c[:k].T[seen], cells_r[:k].T[seen]
    rays = np.nonzero(seen)[0] + first_ray
    inb = info.in_bounds(cols, rows)
    return cols[inb], rows[inb], rays[inb]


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
