"""Per-particle occupancy maps: hit/visit counts on one shared lattice that grows on demand.

Every particle owns its map (the Rao-Blackwellised part of the filter). All maps share one
placement so that scan matching and registration are vectorised across particles: arrays of
shape (N, H, W), indexed ``[particle, row, col]`` with the row/col conventions of
:mod:`diffbot_nav_py.grid`. As in gmapping, a cell's occupancy is ``hits / visits`` (never
visited = unknown) and it is occupied above ``occ_thresh``. The lattice is anchored at a fixed
point (gmapping's ``xmin, ymin``) so that the published map's cells line up with the initial
bounds whichever way the map grows. Counts are uint8; a cell about to saturate has both counts
halved (the ratio is kept).
"""
from __future__ import annotations

import numpy as np

from ..grid import GridInfo, segment_setup
from .scan import PreparedScan

_SATURATE = 250


def free_cells(info: GridInfo, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """Flat indices ``(ray // B * H + row) * W + col`` of the cells rays (N, B) cross, end cells excluded.

    The cells of :func:`diffbot_nav_py.grid.trace_rays` (the same traversal, from its
    ``segment_setup``), but as an unordered set over an (N, H, W) stack of maps whose map i holds
    the rays of row i, with the finished rays dropped at every step instead of masked: map
    registration needs only which cells were crossed, not their order along each ray.
    """
    n, b = x1.shape
    _, (col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r), end_c, end_r, remaining = \
        segment_setup(info, x0, y0, x1, y1)
    width, height = info.width, info.height
    base = np.arange(n * b) // b * (height * width)     # offset of each ray's map
    live = remaining > 0
    arrays = [a[live] for a in (col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r,
                                end_c, end_r, remaining, base)]
    col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r, end_c, end_r, remaining, base = arrays
    out = []
    while col.size:
        inside = (col.view(np.uint64) < width) & (row.view(np.uint64) < height)
        out.append((base + row * width + col)[inside])
        along_c = t_max_c < t_max_r
        along_r = ~along_c
        col = col + step_c * along_c
        row = row + step_r * along_r
        t_max_c = np.where(along_c, t_max_c + t_delta_c, t_max_c)
        t_max_r = np.where(along_r, t_max_r + t_delta_r, t_max_r)
        remaining = remaining - 1
        keep = (remaining > 0) & ((col != end_c) | (row != end_r))
        if not keep.all():
            col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r, end_c, end_r, remaining, base = (
                a[keep] for a in (col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r, end_c,
                                  end_r, remaining, base))
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


class ParticleMaps:
    def __init__(self, count: int, resolution: float, anchor_x: float = 0.0, anchor_y: float = 0.0,
                 grow_margin: float = 2.0) -> None:
        self.resolution = float(resolution)
        self.anchor_x, self.anchor_y = float(anchor_x), float(anchor_y)
        self.grow_margin = float(grow_margin)
        self.col0 = 0   # lattice index of internal column 0
        self.row0 = 0
        self.hits = np.zeros((count, 0, 0), dtype=np.uint8)
        self.visits = np.zeros((count, 0, 0), dtype=np.uint8)

    # placement --------------------------------------------------------------------------
    @property
    def count(self) -> int:
        return self.hits.shape[0]

    @property
    def info(self) -> GridInfo:
        _, height, width = self.hits.shape
        return GridInfo(self.resolution, width, height, self.anchor_x + self.col0 * self.resolution,
                        self.anchor_y + self.row0 * self.resolution)

    def lattice_cell(self, x, y):
        """Lattice (col, row) of world points (independent of the current extent)."""
        return (np.floor((np.asarray(x) - self.anchor_x) / self.resolution).astype(np.int64),
                np.floor((np.asarray(y) - self.anchor_y) / self.resolution).astype(np.int64))

    def ensure(self, xmin: float, ymin: float, xmax: float, ymax: float) -> bool:
        """Grow every map so the box [xmin, xmax] x [ymin, ymax] lies inside; True if it grew."""
        (c_lo, c_hi), (r_lo, r_hi) = self.lattice_cell([xmin, xmax], [ymin, ymax])
        n, height, width = self.hits.shape
        if height and width and c_lo >= self.col0 and r_lo >= self.row0 \
                and c_hi < self.col0 + width and r_hi < self.row0 + height:
            return False
        pad = int(np.ceil(self.grow_margin / self.resolution))
        if height and width:
            # grow by at least a quarter of the current size on the side that overflows
            pad_c, pad_r = max(pad, width // 4), max(pad, height // 4)
            new_c0 = min(self.col0, c_lo - pad_c) if c_lo < self.col0 else self.col0
            new_r0 = min(self.row0, r_lo - pad_r) if r_lo < self.row0 else self.row0
            end_c = self.col0 + width
            end_r = self.row0 + height
            new_c1 = max(end_c, c_hi + 1 + pad_c) if c_hi >= end_c else end_c
            new_r1 = max(end_r, r_hi + 1 + pad_r) if r_hi >= end_r else end_r
        else:
            new_c0, new_r0 = c_lo - pad, r_lo - pad
            new_c1, new_r1 = c_hi + 1 + pad, r_hi + 1 + pad
        shape = (n, new_r1 - new_r0, new_c1 - new_c0)
        hits = np.zeros(shape, dtype=np.uint8)
        visits = np.zeros(shape, dtype=np.uint8)
        if height and width:
            dr, dc = self.row0 - new_r0, self.col0 - new_c0
            hits[:, dr:dr + height, dc:dc + width] = self.hits
            visits[:, dr:dr + height, dc:dc + width] = self.visits
        self.hits, self.visits = hits, visits
        self.col0, self.row0 = new_c0, new_r0
        return True

    # updates -----------------------------------------------------------------------------
    def register(self, poses: np.ndarray, scan: PreparedScan) -> None:
        """Integrate one scan into every particle's map, particle i at poses[i] (x, y, yaw)."""
        poses = np.asarray(poses, dtype=float)
        if len(scan.points) == 0:
            return
        n, b = len(poses), len(scan.points)
        c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
        ox = poses[:, 0:1] + c * scan.laser_x - s * scan.laser_y          # (N, 1)
        oy = poses[:, 1:2] + s * scan.laser_x + c * scan.laser_y
        px = poses[:, 0:1] + c * scan.points[:, 0] - s * scan.points[:, 1]  # (N, B)
        py = poses[:, 1:2] + s * scan.points[:, 0] + c * scan.points[:, 1]
        self.ensure(min(px.min(), ox.min()), min(py.min(), oy.min()),
                    max(px.max(), ox.max()), max(py.max(), oy.max()))
        info = self.info
        _, height, width = self.hits.shape
        free = free_cells(info, np.broadcast_to(ox, px.shape), np.broadcast_to(oy, py.shape), px, py)
        hit_cols, hit_rows = info.world_to_cell(px[:, scan.hit], py[:, scan.hit])
        hit_part = np.broadcast_to(np.arange(n)[:, None], hit_cols.shape)
        ok = info.in_bounds(hit_cols, hit_rows)
        hit = ((hit_part[ok] * height + hit_rows[ok]) * width + hit_cols[ok])
        hits, visits = self.hits.reshape(-1), self.visits.reshape(-1)
        touched = np.concatenate([free, hit])
        full = touched[visits[touched] >= _SATURATE]
        if full.size:
            visits[full] //= 2
            hits[full] //= 2
        visits[free] += 1
        visits[hit] += 1
        hits[hit] += 1

    def resample(self, index: np.ndarray) -> None:
        """Keep the maps of the particles ``index`` (duplicates copied), in that order."""
        index = np.asarray(index)
        if np.array_equal(index, np.arange(self.count)):
            return
        self.hits = self.hits[index]
        self.visits = self.visits[index]

    # read-out ----------------------------------------------------------------------------
    def occupied(self, occ_thresh: float, rows: slice = slice(None), cols: slice = slice(None)) -> np.ndarray:
        """(N, h, w) bool: cells whose hits/visits exceed occ_thresh, in a window of the maps."""
        hits = self.hits[:, rows, cols].astype(np.float32)
        visits = self.visits[:, rows, cols]
        return (visits > 0) & (hits > occ_thresh * visits)

    def occupancy(self, particle: int, occ_thresh: float) -> np.ndarray:
        """OccupancyGrid values (H, W) int8 of one particle's map: -1 unknown, 0 free, 100 occupied."""
        hits = self.hits[particle].astype(np.float32)
        visits = self.visits[particle]
        data = np.where(hits > occ_thresh * visits, 100, 0).astype(np.int8)
        data[visits == 0] = -1
        return data
