"""The global search's bounds: the likelihood field's max-pyramid and a point set made ready for it.

*Bounds* (Hess et al. 2016, section V, with heading groups and merged points). Once per map the
max-pyramid ``P_j[r, c] = max L over rows [r, r + 2^j) x cols [c, c + 2^j)`` of the zero-padded
field (zero beyond the map, :class:`FieldPyramid`) and the free-cell pyramid (any free cell in
the block, :func:`or_pyramid`) are built. A node is (level k, block of 2^k x 2^k robot cells at a
multiple of 2^k, group of G_k consecutive headings). Over the group's headings a point's leaf
offsets span [lo, hi] per axis (exact, the min/max of the two half-groups' ranges), so every
leaf of the node reads L inside the window of 2^k + (hi - lo) cells per axis starting at node
origin + lo: the sum over the points of the window maxima bounds every leaf score in the node.
Window maxima of any size come from P by the sparse-table trick (two overlapping power-of-two
windows per axis); per level the points fall into up to three window sizes (the smallest of
top/4, top/2, top >= the point's spread). Above the leaves, points whose window starts fall in
the same b x b cell block (b = 2 up to level 4, then 4, 8) are merged into one entry
(:func:`merge_ranges`): the union of their ranges, weighted by their count (2.5x fewer lookups
per node at 5 cm voxels, more with denser points, for windows a cell wider). The bound grids are
stored as uint8 rounded up to 1/255 (still bounds; a quarter of the memory for the random
gathers); the leaves read the exact float32 field. Heading groups are about half the block size
in cells of motion of the farthest point (``G_k ≈ 2^(k-1) / (r_max·step/res)``, G_0 = 1): for a
given window size that needs the fewest nodes (G = 2^(k-2) and 2^k both cost 15-20 % more in
the 11 x 9 m test room); with G = 1 at every level and no merging this is Cartographer's
per-heading matcher. :func:`prepare` turns a point set into :class:`PreparedPoints`, whose
``evaluate`` gives the bounds (k > 0) and exact scores (k = 0) of batches of nodes. No ROS.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional

import numpy as np

from .candidates import COV_HALF

__all__ = ["CHUNK", "FieldPyramid", "PreparedPoints", "merge_ranges", "or_pyramid", "prepare"]

CHUNK = 1 << 20              # (nodes x points) lookups per numpy batch
_MERGE_MAX = 8               # largest block (cells) of points merged for a coarse bound
_Q = 255.0                   # bound grids: uint8 in steps of 1/255


def merge_ranges(lo_r, hi_r, lo_c, hi_c, b: int):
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


def or_pyramid(mask: np.ndarray, levels: int) -> List[np.ndarray]:
    """F_k[r, c]: any True in rows [r, r + 2^k) x cols [c, c + 2^k) (map-sized arrays), k < levels."""
    H, W = mask.shape
    top = 1 << (levels - 1)
    padded = np.zeros((H + top, W + top), dtype=bool)
    padded[:H, :W] = mask
    out = [padded[:H, :W].copy()]
    cur = padded
    for k in range(1, levels):
        s = 1 << (k - 1)
        nxt = cur.copy()
        nxt[:-s, :] |= cur[s:, :]
        nxt2 = nxt.copy()
        nxt2[:, :-s] |= nxt[:, s:]
        cur = nxt2
        out.append(cur[:H, :W].copy())
    return out


class FieldPyramid:
    """The likelihood field (H, W) float32 of cells of ``resolution``, zero-padded, with its
    max-pyramid of ``levels`` levels and the window-maximum grids cut from it (cached)."""

    def __init__(self, likelihood: np.ndarray, resolution: float, levels: int, max_point_range: float) -> None:
        self.likelihood = likelihood
        self.resolution = float(resolution)
        self.levels = int(levels)
        self.margin = 0
        self._pyr: Optional[_Pyramid] = None
        self._windows: Dict[tuple, np.ndarray] = {}
        self.build(self.needed_margin(max_point_range))

    def needed_margin(self, r_max: float) -> int:
        """Pad of the pyramid: a point's cell offset reaches r_max / res + 1/2 cells (the windows
        only extend to the high side, where the array's end is zero pad as well; + the
        covariance window's reach beyond the map at level 0); a multiple of 16 (a cache key)."""
        return -(-(int(math.ceil(r_max / self.resolution)) + 2 + COV_HALF) // 16) * 16

    def build(self, margin: int) -> None:
        """The padded likelihood field and its max-pyramid (done once per map, again only if a
        search's points reach farther than the pad)."""
        H, W = self.likelihood.shape
        m = int(margin)
        padded = np.zeros((H + 2 * m, W + 2 * m), dtype=np.float32)
        padded[m:m + H, m:m + W] = self.likelihood
        self.margin = m
        self._pyr = _Pyramid(padded)
        for j in range(self.levels):
            self._pyr.get(j)
        self._windows = {}

    def window(self, size: int, quantized: bool, margin: int) -> np.ndarray:
        """The field's max over [i, i + size) per axis with ``margin`` cells of pad (cached):
        float32, or for bounds uint8 rounded UP to 1/255 (still a bound; a quarter of the
        memory, so that the random gathers stay in cache)."""
        key = (size, quantized, margin)
        w = self._windows.get(key)
        if w is None:
            H, W = self.likelihood.shape
            M = self.margin
            w = self._pyr.window(size)[M - margin:M + H + margin, M - margin:M + W + margin]
            w = np.ceil(w.astype(np.float64) * _Q).astype(np.uint8) if quantized else w.copy()
            if len(self._windows) > 32:
                self._windows.clear()
            self._windows[key] = w
        return w


class PreparedPoints:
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
        step_n = max(1, CHUNK // off.shape[1])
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


def prepare(field: FieldPyramid, pts: np.ndarray, angular_step: Optional[float]) -> PreparedPoints:
    """Heading discretisation, heading groups, bound grids and per-(group, point) offsets for a
    point set (see the module docstring, *Bounds*)."""
    res = field.resolution
    H, W = field.likelihood.shape
    N = pts.shape[0]
    K = field.levels - 1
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
    margin = field.needed_margin(r_ext)
    if margin > field.margin:
        field.build(margin)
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
            merged = merge_ranges(lo_r, hi_r, lo_c, hi_c, min(1 << max(k - 3, 1), _MERGE_MAX))
            if merged[0].shape[1] <= 0.8 * N:
                lo_r, hi_r, lo_c, hi_c, wts = merged
        weights.append(wts)
        spread = np.maximum(hi_r - lo_r, hi_c - lo_c) + 1
        top = int(spread.max())
        classes = np.unique([max(1, -(-top // 4)), max(1, -(-top // 2)), top])
        cls = np.searchsorted(classes, spread)
        stack = [field.window((1 << k) + int(w) - 1, k > 0, margin) for w in classes]
        grids.append(np.stack(stack).ravel() if len(stack) > 1 else stack[0].ravel())
        offsets.append(cls.astype(np.intp) * plane + lo_r.astype(np.intp) * Wp + lo_c)

    return PreparedPoints(nh, step, G, ngroups, grids, offsets, weights, margin, Wp, N)
