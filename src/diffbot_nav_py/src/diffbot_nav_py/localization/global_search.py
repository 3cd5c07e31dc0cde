"""Global pose search: where on the map does a stitched 360° set of scan points fit best?

What
    :func:`stitch_scans` puts the scans of a turn on the spot (each with the odometry pose it was
    taken at) into one point set in the frame of a reference odometry pose, thinned to one point
    per voxel. :class:`GlobalSearch` scores every pose on the map for such a point set and returns
    the ranked, distinct candidate poses (:class:`Candidate`) with a covariance each. No ROS.

How (Olson 2009, "Real-time correlative scan matching"; Hess et al. 2016, "Real-time loop
closure in 2D LIDAR SLAM", section V)
    *Score.* The likelihood field ``L = exp(-d² / 2σ²)`` (d: distance from a cell centre to the
    nearest occupied cell centre, :func:`diffbot_nav_py.grid.distance_field`; ``L = 0`` beyond
    ``max_dist``). score(pose) = mean over the points of L in the cell the transformed point falls
    in (0 off the map). The search space: the robot's cell is any FREE cell (pose at the cell
    centre) and its heading any of ``n = ceil(2π / angular_step)`` headings ``h · 2π / n``; a
    point p then lands in the robot's cell plus ``floor(R(θ) p / resolution + 0.5)`` per axis,
    which is exactly where :meth:`GlobalSearch.score` puts it for that pose.

    *Bounds.* Once per map the max-pyramid ``P_j[r, c] = max L over rows [r, r + 2^j) x cols
    [c, c + 2^j)`` of the zero-padded field (zero beyond the map) and the free-cell pyramid (any
    free cell in the block) are built. A node is (level k, block of 2^k x 2^k robot cells at a
    multiple of 2^k, group of G_k consecutive headings). Over the group's headings a point's
    leaf offsets span [lo, hi] per axis (exact, the min/max of the two half-groups' ranges), so
    every leaf of the node reads L inside the window of 2^k + (hi - lo) cells per axis starting
    at node origin + lo: the sum over the points of the window maxima bounds every leaf score in
    the node. Window maxima of any size come from P by the sparse-table trick (two overlapping
    power-of-two windows per axis); per level the points fall into up to three window sizes
    (the smallest of top/4, top/2, top >= the point's spread). Above the leaves, points whose
    window starts fall in the same b x b cell block (b = 2 up to level 4, then 4, 8) are merged
    into one entry: the union of their ranges, weighted by their count (2.5x fewer lookups per
    node at 5 cm voxels, more with denser points, for windows a cell wider). The bound grids
    are stored as uint8 rounded up to 1/255 (still bounds; a quarter of the memory for the
    random gathers); the leaves read the exact float32 field. Heading groups are about half the
    block size in cells of motion of the farthest point (``G_k ≈ 2^(k-1) / (r_max·step/res)``,
    G_0 = 1): for a given window size that needs the fewest nodes (G = 2^(k-2) and 2^k both
    cost 15-20 % more in the 11 x 9 m test room); with G = 1 at every level and no merging this
    is Cartographer's per-heading matcher. Children: the 4 sub-blocks x the 2 half-groups (or
    the same group where G does not halve).

    *Branch and bound, best-first in batches.* All nodes are evaluated as numpy arrays, one level
    at a time: a batch gathers ``P[node origin + point offset]`` for (nodes x points) at once. A
    pool holds every evaluated, not yet expanded node with its bound. Rounds lower a threshold t
    from the largest bound in steps of 0.05: each round expands, level by level down to the
    leaves, every pooled node with bound >= t; children below t go back to the pool. After a
    round every leaf with score >= t is known, and none below t has been looked at, so leaves
    arrive in decreasing score order: the first leaf is the exact optimum over the discretised
    space, and greedy non-maximum suppression over the leaves in that order (ties by heading,
    row, column) is exact too: a leaf is accepted unless it lies within ``min_separation``
    metres AND ``min_angle_separation`` of an accepted one (both inclusive). A node whose every
    leaf lies in an accepted candidate's suppression zone is dropped without expansion
    (otherwise the thousands of good poses around the best one would be expanded for nothing).
    The search stops when ``max_candidates`` are accepted or t has reached ``keep_ratio`` x best
    (every leaf above that has been decided; never below a mean L of 0.001: a map or point set
    where no pose explains anything gives no candidates), or, once the best is known, when the
    work budget (``max_lookups`` point lookups, checked between rounds) is spent: then the
    candidates are exact down to the threshold reached (``last_stats["threshold"]``,
    ``last_stats["complete"] = False``). ``last_stats`` also counts nodes and lookups (per
    level too), rounds, headings and the heading groups.

    *Covariance.* Score-weighted second moments of the leaf poses within ±8 cells and ±8 heading
    steps of the candidate, every second one (9 x 9 x 9 poses), with weights = score minus 90 %
    of the window's best (the top of the peak), floored in the matrix sense at
    diag(resolution², resolution², angular_step²), so it is positive definite. It describes the
    width of the top of the score peak: at the floor (0.05 m, ~1°) in a room seen all round at
    0.05 m cells; along a featureless corridor it reaches the window (std ~0.25 m along, the
    floor across). It is not a calibrated probability.

Parameters
    ``sigma`` (0.1 m), ``max_dist`` (0.5 m) shape the likelihood field (amcl's
    laser_sigma_hit / laser_likelihood_max_dist). ``levels`` (default: enough that a top block
    spans at least a quarter of the map, at most 8): number of pyramid levels. ``max_point_range``
    (5 m): the pad of the pyramid; points farther out are fine, the pyramid is rebuilt with a
    larger pad on first use. ``max_lookups`` (3e8, about 1.5 s here): the work budget above.
    In :meth:`GlobalSearch.search`: ``angular_step`` (default resolution / farthest point
    range, clipped to [0.5°, 5°], then shrunk so the headings tile 2π), ``region`` = (x, y, yaw,
    dxy, dyaw): only robot cells whose centre is within dxy of (x, y) per axis and headings
    within dyaw of yaw (same heading grid and scores as the global search).

Limits
    The returned pose is the discrete optimum (a cell centre and a heading of the grid); no
    sub-cell refinement. Poses are the robot's cell centres: a pose off by up to half a cell and
    half a heading step from the truth is the best one can expect. The likelihood field has no
    free-space term: a point set that fits a subset of the walls fits them wherever they are, so
    symmetric or repetitive maps give several candidates of nearly equal score (which is the
    point of returning several).

Speed (``/usr/bin/python3 bench/run.py global_search``; CPU time of search(), one core)
    20 x 20 m maps at 0.05 m (400 x 400 cells), a simulated 360° Kinect turn (0.45-4 m, 1 cm
    noise) stitched at 5 cm voxels, defaults (8 candidates, keep_ratio 0.5), load average 5.3
    on the 2 shared cores: a repetitive office 75-171 ms (279-594 points; the 8 look-alike
    places end the search at 0.75-0.8 x best); a random hall where nothing repeats, so the
    search goes down to 0.5 x best, 232-413 ms at 319-451 points, 516 ms at 1149 points (2.5 cm
    voxels) and 581 ms at 1561 points (2 cm voxels). Building the field and pyramid for a map:
    ~0.02 s. The work grows with the points and with the number of poses scoring above the
    final threshold (keep_ratio x best when fewer than max_candidates distinct places score
    that well); a search that needs more than ``max_lookups`` stops early, as above.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from diffbot_base.kinematics import wrap_angle
from diffbot_nav_py.grid import GridInfo, distance_field
from diffbot_nav_py.slam.pose import compose, inverse

__all__ = ["Candidate", "GlobalSearch", "stitch_scans"]

_TOL = 1e-5                  # float32 sums: a bound may come out this much below a leaf it covers
_CHUNK = 1 << 20             # (nodes x points) lookups per numpy batch
_ROUND_STEP = 0.05           # threshold decrement per round (score units)
_MERGE_MAX = 8               # largest block (cells) of points merged for a coarse bound
_MIN_SCORE = 1e-3            # poses explaining less than this (mean L) are never candidates
_COV_HALF = 8                # covariance window: +/- cells and +/- heading steps ...
_COV_STRIDE = 2              # ... every second one (9 x 9 x 9 leaves)
_COV_DROP = 0.1              # weights: score minus 90 % of the window's best (the peak's top)
_Q = 255.0                   # bound grids: uint8 in steps of 1/255
_ZONE_CELLS = 1 << 25        # largest suppression-zone raster per level (bools)


# ------------------------------------------------------------------------------------------------
# stitching
# ------------------------------------------------------------------------------------------------
def stitch_scans(scans, reference_pose, voxel: Optional[float] = 0.05,
                 max_range: Optional[float] = None) -> np.ndarray:
    """Endpoints of several scans as one (N, 2) point set in the frame of ``reference_pose``.

    ``scans``: iterable of (odom pose (x, y, yaw) of the base at that scan, beam headings
    relative to the base heading [rad] (array), ranges [m] (array)). NaN (no reading), +/-inf
    (nothing within range), ranges <= 0 and, with ``max_range``, ranges beyond it are dropped.
    Each endpoint is taken from its scan's odom pose into the frame of ``reference_pose`` (an
    odom pose, normally the latest one). ``voxel`` (> 0): one point per voxel x voxel cell of the
    reference frame, the mean of the endpoints in it (deterministic; None or 0: no thinning).
    """
    ref_inv = inverse(np.asarray(reference_pose, dtype=float))
    chunks = []
    for i, scan in enumerate(scans):
        pose, headings, ranges = scan
        headings = np.asarray(headings, dtype=float).ravel()
        ranges = np.asarray(ranges, dtype=float).ravel()
        if headings.shape != ranges.shape:
            raise ValueError(f"scan {i}: {headings.size} beam headings but {ranges.size} ranges")
        ok = np.isfinite(ranges) & np.isfinite(headings) & (ranges > 0.0)
        if max_range is not None:
            ok &= ranges <= max_range
        if not ok.any():
            continue
        r, a = ranges[ok], headings[ok]
        rel = compose(ref_inv, np.asarray(pose, dtype=float))              # scan base in reference
        local = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)], axis=-1)
        chunks.append(compose(rel, local)[:, :2])
    if not chunks:
        return np.zeros((0, 2))
    pts = np.concatenate(chunks)
    if voxel is None or voxel <= 0:
        return pts
    keys = np.floor(pts / voxel).astype(np.int64)
    _, first, inv, counts = np.unique(keys, axis=0, return_index=True, return_inverse=True,
                                      return_counts=True)
    inv = inv.ravel()
    sums = np.zeros((counts.size, 2))
    np.add.at(sums, inv, pts)
    means = sums / counts[:, None]
    return means[np.argsort(first, kind="stable")]      # in order of first appearance


# ------------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Candidate:
    """A pose of the reference frame (the robot) in the map with its score and covariance."""

    x: float
    y: float
    yaw: float
    score: float               # mean per-point likelihood-field value in [0, 1]
    covariance: np.ndarray = field(repr=False, compare=False)   # 3x3 (x, y, yaw)

    @property
    def pose(self) -> Tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
def _merge_ranges(lo_r, hi_r, lo_c, hi_c, b: int):
    """Per row (heading group), merge the points whose (lo_r, lo_c) fall in the same b x b block:
    (lo_r, hi_r, lo_c, hi_c, weights) of shape (groups, U), the union of the members' ranges and
    their count; rows with fewer than U entries are padded with their first entry at weight 0."""
    ng, n = lo_r.shape
    br, bc = lo_r // b, lo_c // b
    key = (br - br.min()) * (int(bc.max() - bc.min()) + 1) + (bc - bc.min())
    order = np.argsort(key, axis=1)                          # per row: blocks together
    sk = np.take_along_axis(key, order, axis=1)
    new_block = np.ones(sk.shape, dtype=bool)
    new_block[:, 1:] = sk[:, 1:] != sk[:, :-1]
    starts = np.flatnonzero(new_block.ravel())
    row = starts // n
    order = (order + (np.arange(ng) * n)[:, None]).ravel()
    parts = [np.minimum.reduceat(lo_r.ravel()[order], starts),
             np.maximum.reduceat(hi_r.ravel()[order], starts),
             np.minimum.reduceat(lo_c.ravel()[order], starts),
             np.maximum.reduceat(hi_c.ravel()[order], starts)]
    count = np.diff(np.r_[starts, ng * n]).astype(np.float32)
    first = np.searchsorted(row, np.arange(ng))
    pos = np.arange(starts.size) - first[row]
    u = int(pos.max()) + 1
    out = []
    for part in parts:
        arr = np.repeat(part[first][:, None], u, axis=1)
        arr[row, pos] = part
        out.append(arr)
    w = np.zeros((ng, u), dtype=np.float32)
    w[row, pos] = count
    return (*out, w)


class _Pyramid:
    """Power-of-two window maxima of a padded grid (level j: window 2^j), built on demand."""

    def __init__(self, padded: np.ndarray) -> None:
        self.levels = [padded]

    def get(self, j: int) -> np.ndarray:
        while len(self.levels) <= j:
            prev = self.levels[-1]
            s = 1 << (len(self.levels) - 1)
            nxt = prev.copy()
            np.maximum(nxt[:-s, :], prev[s:, :], out=nxt[:-s, :])
            tmp = nxt.copy()
            np.maximum(tmp[:, :-s], nxt[:, s:], out=tmp[:, :-s])
            self.levels.append(tmp)
        return self.levels[j]

    def window(self, size: int) -> np.ndarray:
        """max over [i, i + size) per axis for any size >= 1 (two overlapping 2^j windows)."""
        j = size.bit_length() - 1
        p = self.get(j)
        d = size - (1 << j)
        if d == 0:
            return p
        out = p.copy()
        np.maximum(out[:-d, :], p[d:, :], out=out[:-d, :])
        tmp = out.copy()
        np.maximum(tmp[:, :-d], out[:, d:], out=tmp[:, :-d])
        return tmp


# ------------------------------------------------------------------------------------------------
# the search
# ------------------------------------------------------------------------------------------------
class _Prepared:
    """A point set made ready for one search: headings, groups, bound grids, offsets, counters."""

    def __init__(self, nh, step, G, ngroups, grids, offsets, weights, margin, Wp, N) -> None:
        self.nh, self.step, self.G, self.ngroups = nh, step, G, ngroups
        self.grids, self.offsets, self.weights = grids, offsets, weights
        self.margin, self.Wp, self.N = margin, Wp, N
        self.nodes = 0
        self.lookups = 0
        self.per_level = [0] * len(G)

    def evaluate(self, k: int, a: np.ndarray, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Bounds (k > 0) or exact scores (k = 0) of the nodes (heading group a, block origin
        row r, col c) of level k, as mean L per point."""
        out = np.empty(a.size, dtype=np.float64)
        if a.size == 0:
            return out
        m, Wp = self.margin, self.Wp
        base = (r + m) * Wp + (c + m)
        grid, off, wts = self.grids[k], self.offsets[k], self.weights[k]
        step_n = max(1, _CHUNK // off.shape[1])
        for i in range(0, a.size, step_n):
            sel = a[i:i + step_n]
            idx = np.take(off, sel, axis=0)
            idx += base[i:i + step_n, None]
            if wts is not None:            # merged entries: integer counts x uint8, exact in float32
                out[i:i + step_n] = np.einsum("ij,ij->i", np.take(grid, idx), np.take(wts, sel, axis=0)) / _Q
            elif k:
                out[i:i + step_n] = np.take(grid, idx).sum(axis=1, dtype=np.uint32) / _Q
            else:
                out[i:i + step_n] = np.take(grid, idx).sum(axis=1)     # float32 pairwise sum
        self.nodes += a.size
        self.per_level[k] += a.size
        self.lookups += a.size * off.shape[1]
        return out / self.N


class GlobalSearch:
    """Branch-and-bound search of a map's likelihood field for a point set (see module docstring)."""

    def __init__(self, occupied: np.ndarray, free: np.ndarray, info: GridInfo, sigma: float = 0.1,
                 max_dist: float = 0.5, levels: Optional[int] = None, max_point_range: float = 5.0,
                 max_lookups: float = 3e8) -> None:
        occupied = np.asarray(occupied, dtype=bool)
        free = np.asarray(free, dtype=bool)
        if occupied.shape != info.shape or free.shape != info.shape:
            raise ValueError(f"grid shapes {occupied.shape}, {free.shape} do not match info {info.shape}")
        if not sigma > 0 or not max_dist > 0:
            raise ValueError(f"sigma and max_dist must be > 0, got {sigma!r}, {max_dist!r}")
        self.info = info
        self.sigma = float(sigma)
        self.max_dist = float(max_dist)
        self.free = free & ~occupied
        d = distance_field(occupied, info.resolution)
        field_ = np.exp(-np.square(d) / (2.0 * self.sigma ** 2))
        field_[~(d <= self.max_dist)] = 0.0
        self.likelihood = field_.astype(np.float32)          # (H, W), L per cell
        H, W = info.shape
        if levels is None:
            levels = int(np.clip(math.ceil(math.log2(max(max(H, W), 1) / 4.0)) + 1, 1, 8))
        if int(levels) < 1:
            raise ValueError(f"levels must be >= 1, got {levels!r}")
        self.levels = int(levels)
        self.max_lookups = float(max_lookups)
        self.last_stats: Dict[str, float] = {}
        self._margin = 0
        self._pyr: Optional[_Pyramid] = None
        self._windows: Dict[int, np.ndarray] = {}
        self._free_pyr = self._or_pyramid(self.free)
        self._build(self._needed_margin(max_point_range))

    # -- precomputation --------------------------------------------------------------------------
    def _needed_margin(self, r_max: float) -> int:
        """Pad of the pyramid: a point's cell offset reaches r_max / res + 1/2 cells (the windows
        only extend to the high side, where the array's end is zero pad as well)."""
        return -(-(int(math.ceil(r_max / self.info.resolution)) + 2 + _COV_HALF) // 16) * 16

    def _build(self, margin: int) -> None:
        """The padded likelihood field and its max-pyramid (done once per map, again only if a
        search's points reach farther than the pad)."""
        H, W = self.info.shape
        m = int(margin)
        padded = np.zeros((H + 2 * m, W + 2 * m), dtype=np.float32)
        padded[m:m + H, m:m + W] = self.likelihood
        self._margin = m
        self._pyr = _Pyramid(padded)
        for j in range(self.levels):
            self._pyr.get(j)
        self._windows = {}

    def _window(self, size: int, quantized: bool, margin: int) -> np.ndarray:
        """The field's max over [i, i + size) per axis with ``margin`` cells of pad (cached):
        float32, or for bounds uint8 rounded UP to 1/255 (still a bound; a quarter of the
        memory, so that the random gathers stay in cache)."""
        key = (size, quantized, margin)
        w = self._windows.get(key)
        if w is None:
            H, W = self.info.shape
            M = self._margin
            w = self._pyr.window(size)[M - margin:M + H + margin, M - margin:M + W + margin]
            w = np.ceil(w.astype(np.float64) * _Q).astype(np.uint8) if quantized else w.copy()
            if len(self._windows) > 32:
                self._windows.clear()
            self._windows[key] = w
        return w

    def _or_pyramid(self, mask: np.ndarray) -> List[np.ndarray]:
        """F_k[r, c]: any True in rows [r, r + 2^k) x cols [c, c + 2^k) (map-sized arrays)."""
        H, W = mask.shape
        top = 1 << (self.levels - 1)
        padded = np.zeros((H + top, W + top), dtype=bool)
        padded[:H, :W] = mask
        out = [padded[:H, :W].copy()]
        cur = padded
        for k in range(1, self.levels):
            s = 1 << (k - 1)
            nxt = cur.copy()
            nxt[:-s, :] |= cur[s:, :]
            nxt2 = nxt.copy()
            nxt2[:, :-s] |= nxt[:, s:]
            cur = nxt2
            out.append(cur[:H, :W].copy())
        return out

    # -- scoring -----------------------------------------------------------------------------------
    @staticmethod
    def _check_points(points) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must be an (N, 2) array, got shape {pts.shape}")
        if pts.shape[0] == 0:
            raise ValueError("no points to match: the scans had no finite reading")
        if not np.isfinite(pts).all():
            raise ValueError("points must be finite (drop NaN/inf readings first, see stitch_scans)")
        return pts

    def score(self, points, poses) -> np.ndarray:
        """Scores (M,) of the poses (M, 3) (x, y, yaw of the robot in the map): mean over the
        points of L in the cell each transformed point falls in, 0 off the map."""
        pts = self._check_points(points)
        poses = np.atleast_2d(np.asarray(poses, dtype=float))
        if poses.shape[-1] != 3:
            raise ValueError(f"poses must be (M, 3), got shape {poses.shape}")
        info = self.info
        H, W = info.shape
        out = np.empty(poses.shape[0])
        n = pts.shape[0]
        step = max(1, _CHUNK // n)
        for i in range(0, poses.shape[0], step):
            p = poses[i:i + step]
            c, s = np.cos(p[:, 2:3]), np.sin(p[:, 2:3])
            wx = p[:, 0:1] + c * pts[:, 0] - s * pts[:, 1]
            wy = p[:, 1:2] + s * pts[:, 0] + c * pts[:, 1]
            col, row = info.world_to_cell(wx, wy)
            ok = (col >= 0) & (col < W) & (row >= 0) & (row < H)
            vals = np.zeros(wx.shape, dtype=np.float64)
            vals[ok] = self.likelihood[row[ok], col[ok]]
            out[i:i + step] = vals.mean(axis=1)
        return out

    def _prepare(self, pts: np.ndarray, angular_step: Optional[float]) -> "_Prepared":
        """Heading discretisation, heading groups, bound grids and per-(group, point) offsets for a
        point set (see the module docstring, *Bounds*)."""
        info = self.info
        res = info.resolution
        H, W = info.shape
        N = pts.shape[0]
        K = self.levels - 1
        r_ext = float(np.max(np.hypot(pts[:, 0], pts[:, 1])))
        if angular_step is None:
            angular_step = float(np.clip(res / max(r_ext, 1e-9), math.radians(0.5), math.radians(5.0)))
        if not angular_step > 0:
            raise ValueError(f"angular_step must be > 0, got {angular_step!r}")
        nh = max(1, int(math.ceil(2.0 * math.pi / angular_step - 1e-9)))
        step = 2.0 * math.pi / nh

        # heading groups per level: G_k ~ 2^(k-1) / (cells moved per heading step at r_ext)
        motion = max(r_ext * step / res, 1e-9)
        g = [0] * (K + 1)
        for k in range(1, K + 1):
            gk = int(math.floor(math.log2(max((1 << (k - 1)) / motion, 1.0))))
            g[k] = int(min(max(gk, g[k - 1]), g[k - 1] + 1, max(0, math.ceil(math.log2(nh)))))
        G = [1 << gk for gk in g]
        ngroups = [-(-nh // Gk) for Gk in G]

        # the leaves' cell offsets of every point at every heading, and per level the exact
        # range of them over each heading group (min/max of the two half-groups below)
        th = np.arange(nh) * step
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        off_c = np.floor((c * pts[:, 0] - s * pts[:, 1]) / res + 0.5).astype(np.int32)   # (small:
        off_r = np.floor((s * pts[:, 0] + c * pts[:, 1]) / res + 0.5).astype(np.int32)   # cells)
        ranges = [(off_r, off_r, off_c, off_c)]
        for k in range(1, K + 1):
            prev = ranges[-1]
            if G[k] == G[k - 1]:
                ranges.append(prev)
                continue
            rows = 2 * ngroups[k]
            halves = []
            for i, arr in enumerate(prev):
                if arr.shape[0] < rows:                     # odd count: repeat the last group
                    arr = np.concatenate([arr, arr[-1:].repeat(rows - arr.shape[0], axis=0)])
                arr = arr.reshape(ngroups[k], 2, N)
                halves.append(arr.min(axis=1) if i % 2 == 0 else arr.max(axis=1))
            ranges.append(tuple(halves))
        # per level a pad of m_k cells holds every window a node can start at (|offset| <=
        # r_ext / res + 1/2; + the covariance window's reach beyond the map at level 0)
        margin = -(-(int(math.ceil(r_ext / res)) + 2 + _COV_HALF) // 16) * 16    # (cache key)
        need = self._needed_margin(r_ext)
        if need > self._margin:
            self._build(need)
        # per level: a point whose offsets over a group span w cells per axis reads the max over
        # a window of 2^k + w - 1 cells; a few window classes per level (smallest one >= w)
        # Above the leaves, the points whose offsets start in the same b x b cell block (b = 2 up
        # to level 4, then 4, 8) are merged into one entry with their count as weight and the
        # union of their ranges: its window covers every member's, so count x its maximum bounds
        # the members' sum. About 2.5x fewer lookups per node at b = 2 with 5 cm voxels (more
        # with denser points) for windows one cell wider; more nodes pass, but in the random
        # hall of the bench it saves 28 % of the lookups at 451 points and 63 % at 1561.
        grids, offsets, weights = [], [], []
        Wp = W + 2 * margin
        plane = (H + 2 * margin) * Wp
        for k in range(K + 1):
            lo_r, hi_r, lo_c, hi_c = ranges[k]
            wts = None
            if k >= 1 and N > 1:
                merged = _merge_ranges(lo_r, hi_r, lo_c, hi_c, min(1 << max(k - 3, 1), _MERGE_MAX))
                if merged[0].shape[1] <= 0.8 * N:
                    lo_r, hi_r, lo_c, hi_c, wts = merged
            weights.append(wts)
            spread = np.maximum(hi_r - lo_r, hi_c - lo_c) + 1
            top = int(spread.max())
            classes = np.unique([max(1, -(-top // 4)), max(1, -(-top // 2)), top])
            cls = np.searchsorted(classes, spread)
            stack = [self._window((1 << k) + int(w) - 1, k > 0, margin) for w in classes]
            grids.append(np.stack(stack).ravel() if len(stack) > 1 else stack[0].ravel())
            offsets.append(cls.astype(np.intp) * plane + lo_r.astype(np.intp) * Wp + lo_c)

        return _Prepared(nh, step, G, ngroups, grids, offsets, weights, margin, Wp, N)

    # -- search ------------------------------------------------------------------------------------
    def search(self, points, max_candidates: int = 8, min_separation: float = 1.0,
               min_angle_separation: float = math.radians(45), keep_ratio: float = 0.5,
               angular_step: Optional[float] = None, region=None) -> List[Candidate]:
        """Ranked (best first), distinct candidate poses of the robot for ``points`` (N, 2) given
        in the robot frame; see the module docstring. ``region`` = (x, y, yaw, dxy, dyaw) limits
        the search to robot cells within dxy (per axis) of (x, y) and headings within dyaw of yaw."""
        pts = self._check_points(points)
        if max_candidates < 1:
            return []
        info = self.info
        res = info.resolution
        H, W = info.shape
        N = pts.shape[0]
        prep = self._prepare(pts, angular_step)
        nh, step, G, ngroups = prep.nh, prep.step, prep.G, prep.ngroups
        K = len(G) - 1
        evaluate = prep.evaluate

        # allowed robot cells and headings
        if region is None:
            fpyr = self._free_pyr
            head_ok = np.ones(nh, dtype=bool)
        else:
            rx, ry, ryaw, dxy, dyaw = (float(v) for v in region)
            cx, cy = info.cell_to_world(np.arange(W), np.arange(H))
            box = (np.abs(cy - ry) <= dxy + 1e-9)[:, None] & (np.abs(cx - rx) <= dxy + 1e-9)[None, :]
            fpyr = self._or_pyramid(self.free & box)
            head_ok = np.abs(wrap_angle(np.arange(nh) * step - ryaw)) <= dyaw + 1e-9
        if not fpyr[0].any() or not head_ok.any():
            self.last_stats = dict(nodes=0, lookups=0, rounds=0, threshold=1.0, complete=True,
                                   headings=nh, points=N)
            return []
        group_ok = []
        for k in range(K + 1):
            padded = np.zeros(ngroups[k] * G[k], dtype=bool)
            padded[:nh] = head_ok
            group_ok.append(padded.reshape(ngroups[k], G[k]).any(axis=1))

        accepted: List[Tuple[int, int, int, float]] = []      # (h, row, col, score)
        # "within": distance <= min_separation and heading difference <= min_angle_separation
        # (a hair of slack so that poses exactly min_separation apart count as within)
        sep2 = (min_separation / res) ** 2 * (1 + 1e-9)        # in cells^2
        ang_steps = min_angle_separation / step * (1 + 1e-9)   # in heading steps
        ang_rad = min_angle_separation * (1 + 1e-9)
        half_turn = nh // 2

        # nodes entirely inside accepted candidates' zones: per level k >= 1 a raster over
        # (heading group, block row, block col), marked when a candidate is accepted; leaves are
        # left to the NMS
        zones: List[Optional[np.ndarray]] = [None] * (K + 1)
        sep_cells = math.sqrt(sep2)

        def node_inside(k, a, r, c, h0, r0, c0):
            size = (1 << k) - 1
            first = a * G[k]
            last = np.minimum(first + G[k], nh) - 1
            dr = np.maximum(np.abs(r - r0), np.abs(r + size - r0))
            dc = np.maximum(np.abs(c - c0), np.abs(c + size - c0))
            d0 = (first - h0 + half_turn) % nh - half_turn        # heading steps, wrapped
            d1 = d0 + (last - first)
            return ((dr * dr + dc * dc) <= sep2) & (d0 >= -ang_steps) & (d1 <= ang_steps)

        def mark(h0, r0, c0):
            for k in range(1, K + 1):
                B = 1 << k
                shape = (ngroups[k], -(-H // B), -(-W // B))
                if shape[0] * shape[1] * shape[2] > _ZONE_CELLS:
                    continue                                       # excluded() loops instead
                if zones[k] is None:
                    zones[k] = np.zeros(shape, dtype=bool)
                rows = np.arange(max(0, int(r0 - sep_cells) // B), min(shape[1], int(r0 + sep_cells) // B + 1))
                cols = np.arange(max(0, int(c0 - sep_cells) // B), min(shape[2], int(c0 + sep_cells) // B + 1))
                span = int(ang_steps // G[k]) + 2
                groups = np.unique((h0 // G[k] + np.arange(-span, span + 1)) % ngroups[k])
                R, C = np.meshgrid(rows * B, cols * B, indexing="ij")
                size = B - 1
                dr = np.maximum(np.abs(R - r0), np.abs(R + size - r0))
                dc = np.maximum(np.abs(C - c0), np.abs(C + size - c0))
                pos = (dr * dr + dc * dc) <= sep2
                first = groups * G[k]
                last = np.minimum(first + G[k], nh) - 1
                d0 = (first - h0 + half_turn) % nh - half_turn
                head = (d0 >= -ang_steps) & (d0 + (last - first) <= ang_steps)
                if head.any() and pos.any():
                    zones[k][np.ix_(groups[head], rows, cols)] |= pos[None, :, :]

        def excluded(k, a, r, c):
            """True where every leaf of the node lies in an accepted candidate's zone."""
            out = np.zeros(a.size, dtype=bool)
            if not accepted or a.size == 0 or k == 0:
                return out
            if zones[k] is not None:
                return zones[k][a, r >> k, c >> k]
            for h0, r0, c0, _ in accepted:
                out |= node_inside(k, a, r, c, h0, r0, c0)
            return out

        def children(k, a, r, c):
            half = 1 << (k - 1)
            if G[k - 1] < G[k]:
                a = np.concatenate([2 * a, 2 * a + 1])
                r = np.concatenate([r, r])
                c = np.concatenate([c, c])
            a = np.concatenate([a, a, a, a])
            r = np.concatenate([r, r, r + half, r + half])
            c = np.concatenate([c, c + half, c, c + half])
            ok = (r < H) & (c < W) & (a < ngroups[k - 1])
            a, r, c = a[ok], r[ok], c[ok]
            ok = fpyr[k - 1][r, c] & group_ok[k - 1][a]
            a, r, c = a[ok], r[ok], c[ok]
            ok = ~excluded(k - 1, a, r, c)
            return a[ok], r[ok], c[ok]

        # roots
        B = 1 << K
        rr, cc = np.meshgrid(np.arange(0, H, B), np.arange(0, W, B), indexing="ij")
        a0 = np.repeat(np.arange(ngroups[K]), rr.size)
        r0 = np.tile(rr.ravel(), ngroups[K])
        c0 = np.tile(cc.ravel(), ngroups[K])
        ok = fpyr[K][r0, c0] & group_ok[K][a0]
        a0, r0, c0 = a0[ok], r0[ok], c0[ok]
        pool: List[List[Tuple[np.ndarray, ...]]] = [[] for _ in range(K + 1)]
        pool[K].append((a0, r0, c0, evaluate(K, a0, r0, c0)))

        def pool_max():
            best = -np.inf
            for lst in pool:
                for t4 in lst:
                    if t4[3].size:
                        best = max(best, float(t4[3].max()))
            return best

        best_score = None
        t = max(pool_max(), _MIN_SCORE)
        rounds = 0
        complete = True
        while True:
            rounds += 1
            if best_score is not None:
                t = max(t, keep_ratio * best_score, _MIN_SCORE)
            # pull pooled nodes with bound >= t
            frontier = []
            for k in range(K + 1):
                if pool[k]:
                    a, r, c, b = (np.concatenate(x) for x in zip(*pool[k]))
                    take = b >= t - _TOL
                    pool[k] = [(a[~take], r[~take], c[~take], b[~take])]
                    a, r, c, b = a[take], r[take], c[take], b[take]
                    if accepted:
                        keep = ~excluded(k, a, r, c)
                        a, r, c, b = a[keep], r[keep], c[keep], b[keep]
                    frontier.append([a, r, c, b])
                else:
                    frontier.append([np.zeros(0, np.intp)] * 3 + [np.zeros(0)])
            for k in range(K, 0, -1):
                a, r, c, _ = frontier[k]
                if a.size == 0:
                    continue
                ca, cr, cc_ = children(k, a, r, c)
                b = evaluate(k - 1, ca, cr, cc_)
                take = b >= t - _TOL
                pool[k - 1].append((ca[~take], cr[~take], cc_[~take], b[~take]))
                fa, fr, fc, fb = frontier[k - 1]
                frontier[k - 1] = [np.concatenate([fa, ca[take]]), np.concatenate([fr, cr[take]]),
                                   np.concatenate([fc, cc_[take]]), np.concatenate([fb, b[take]])]
            # leaves with score >= t, greedy NMS in decreasing score order
            la, lr, lc, lb = frontier[0]
            order = np.lexsort((lc, lr, la, -lb))     # by score, ties by heading, row, col
            la, lr, lc, lb = la[order], lr[order], lc[order], lb[order]
            alive = np.ones(la.size, dtype=bool)
            for h, r_, c_, _ in accepted:
                alive &= ~self._in_zone(la, lr, lc, h, r_, c_, step, sep2, ang_rad)
            while len(accepted) < max_candidates:
                idx = np.flatnonzero(alive)
                if idx.size == 0:
                    break
                i = idx[0]
                if best_score is None:
                    best_score = float(lb[i])
                if lb[i] < max(keep_ratio * best_score, _MIN_SCORE) - _TOL:
                    break
                accepted.append((int(la[i]), int(lr[i]), int(lc[i]), float(lb[i])))
                mark(int(la[i]), int(lr[i]), int(lc[i]))
                alive &= ~self._in_zone(la, lr, lc, int(la[i]), int(lr[i]), int(lc[i]), step, sep2, ang_rad)
            if len(accepted) >= max_candidates:
                break
            if t <= max(keep_ratio * best_score if best_score is not None else 0.0, _MIN_SCORE) + _TOL:
                break                   # every leaf down to the stop threshold has been decided
            rest = pool_max()
            if rest == -np.inf:
                break
            if best_score is not None and prep.lookups > self.max_lookups:
                complete = False
                break
            t = max(min(t - _ROUND_STEP, rest), _MIN_SCORE)

        self.last_stats = dict(nodes=prep.nodes, lookups=prep.lookups, rounds=rounds,
                               threshold=float(t), complete=complete, headings=nh, points=N,
                               angular_step=step, per_level=prep.per_level, heading_groups=G)
        out = []
        d = np.arange(-_COV_HALF, _COV_HALF + 1, _COV_STRIDE)
        dr, dc, dh = (x.ravel() for x in np.meshgrid(d, d, d, indexing="ij"))
        for h, row, col, _ in accepted:
            # the score surface around the leaf: leaves within +/- _COV_HALF cells and steps
            s = evaluate(0, (h + dh) % nh, row + dr, col + dc)
            x, y = info.cell_to_world(col, row)
            yaw = float(wrap_angle(h * step))
            exact = float(self.score(pts, [(float(x), float(y), yaw)])[0])
            offsets_m = np.stack([dc * res, dr * res, dh * step], axis=-1)
            cov = self._covariance(s, offsets_m, (res * res, res * res, step * step))
            out.append(Candidate(float(x), float(y), yaw, exact, cov))
        return out

    @staticmethod
    def _in_zone(a, r, c, h0, r0, c0, step, sep2, ang):
        """Leaves (heading a, row r, col c) within the separation of the leaf (h0, r0, c0)."""
        dr, dc = r - r0, c - c0
        return ((dr * dr + dc * dc) <= sep2) & (np.abs(wrap_angle((a - h0) * step)) <= ang)

    @staticmethod
    def _covariance(s: np.ndarray, offsets: np.ndarray, floor) -> np.ndarray:
        """Score-weighted second moments of the pose offsets (M, 3) around the peak (weights:
        score above _COV_DROP below the window's highest), floored in the matrix sense at
        diag(floor)."""
        w = np.maximum(s - (1.0 - _COV_DROP) * s.max(), 0.0)
        if w.sum() > 0:
            mean = (w[:, None] * offsets).sum(axis=0) / w.sum()
            diff = offsets - mean
            cov = (w[:, None] * diff).T @ diff / w.sum()
        else:
            cov = np.zeros((3, 3))
        floor = np.asarray(floor, dtype=float)
        cov = 0.5 * (cov + cov.T)
        scale = 1.0 / np.sqrt(floor)
        ev, vec = np.linalg.eigh(cov * scale[:, None] * scale[None, :])
        cov = (vec * np.maximum(ev, 1.0)) @ vec.T / (scale[:, None] * scale[None, :])
        cov = 0.5 * (cov + cov.T)
        cov.setflags(write=False)
        return cov
