"""Histogram bins, clusters and weighted pose statistics of a particle set (amcl's pf_kdtree, pf.c).

Bins are upstream's kd-tree leaves: 0.5 m x 0.5 m x 10 degrees. Non-empty bins that touch
(keys differing by at most 1 in every dimension; yaw bins wrap around at ±pi, which upstream's
unwrapped keys do not) form one cluster. The pose estimate is the weighted mean of the heaviest
cluster, with the circular mean of yaw.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

BIN_XY = 0.5                       # [m]
BIN_YAW = math.radians(10.0)       # [rad]
YAW_BINS = 36                      # 2 pi / 10 degrees
_OFFSET = 1 << 20                  # keeps x/y bin numbers non-negative in the packed key
_SHIFT_Y = 64
_SHIFT_X = 64 * (1 << 21)
_STRUCTURE = np.ones((3, 3, 3), dtype=bool)  # 26-connectivity for ndimage.label
# half of the 26 neighbour offsets: the graph is undirected, so each touching pair is found once
_NEIGHBOURS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if d > (0, 0, 0)])


def bin_indices(poses: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kx, ky, kyaw) bin numbers of (N, 3) poses; kyaw in [0, 36)."""
    kx = np.floor(poses[:, 0] / BIN_XY).astype(np.int64)
    ky = np.floor(poses[:, 1] / BIN_XY).astype(np.int64)
    kt = np.floor(poses[:, 2] / BIN_YAW)
    kt -= YAW_BINS * np.floor(kt / YAW_BINS)   # % 36 in floating point (exact for integers)
    return kx, ky, kt.astype(np.int64)


def _pack(kx, ky, kt) -> np.ndarray:
    return (kx + _OFFSET) * _SHIFT_X + (ky + _OFFSET) * _SHIFT_Y + kt


def bin_keys(poses: np.ndarray) -> np.ndarray:
    """One int64 key per pose naming its histogram bin."""
    return _pack(*bin_indices(poses))


def count_bins(poses: np.ndarray) -> int:
    """Number of non-empty bins (upstream's kd-tree leaf count)."""
    return int(np.unique(bin_keys(poses)).size) if len(poses) else 0


DENSE_LIMIT = 400_000  # bins in the bounding box up to which clustering labels a dense grid
_RADIX_LIMIT = 1 << 16  # dense boxes this small sort their bin numbers as uint16 (radix sort)


@dataclass
class Bins:
    """The histogram bins of a particle set, computed once and shared by KLD and clustering.

    kx, ky, kt: bin numbers per pose (kt in [0, 36)); x0, y0, nx, ny: the bounding box of
    kx, ky; dense: each pose's bin as a flat index into the (nx, ny, 36) box (yaw fastest), or
    None when the box has more than DENSE_LIMIT bins.
    """

    kx: np.ndarray
    ky: np.ndarray
    kt: np.ndarray
    x0: int
    y0: int
    nx: int
    ny: int
    dense: Optional[np.ndarray]

    @classmethod
    def of(cls, poses: np.ndarray) -> "Bins":
        kx, ky, kt = bin_indices(poses)
        if kx.size == 0:
            return cls(kx, ky, kt, 0, 0, 0, 0, np.zeros(0, dtype=np.int64))
        x0, y0 = int(kx.min()), int(ky.min())
        nx, ny = int(kx.max()) - x0 + 1, int(ky.max()) - y0 + 1
        dense = None
        if nx * ny * YAW_BINS <= DENSE_LIMIT:
            dense = ((kx - x0) * ny + (ky - y0)) * YAW_BINS + kt
        return cls(kx, ky, kt, x0, y0, nx, ny, dense)

    @property
    def size(self) -> int:
        return int(self.kx.size)

    def prefix(self, n: int) -> "Bins":
        """The bins of the first n poses (same box: it may be larger than theirs)."""
        return Bins(self.kx[:n], self.ky[:n], self.kt[:n], self.x0, self.y0, self.nx, self.ny,
                    None if self.dense is None else self.dense[:n])

    def first_occurrences(self) -> np.ndarray:
        """Bool mask: pose i is the first (lowest index) of its bin."""
        n = self.size
        mask = np.zeros(n, dtype=bool)
        if n == 0:
            return mask
        if self.dense is not None and self.nx * self.ny * YAW_BINS <= _RADIX_LIMIT:
            keys = self.dense.astype(np.uint16)
        else:
            keys = _pack(self.kx, self.ky, self.kt)
        order = np.argsort(keys, kind="stable")  # stable: equal bins keep their pose order
        ordered = keys[order]
        starts = np.empty(n, dtype=bool)
        starts[0] = True
        np.not_equal(ordered[1:], ordered[:-1], out=starts[1:])
        mask[order[starts]] = True
        return mask


def cluster_labels(poses: np.ndarray, bins: Optional[Bins] = None) -> Tuple[np.ndarray, int]:
    """Cluster number of every pose and the number of clusters (touching bins merge).

    Dense path: label the bounding box of the occupied bins with scipy.ndimage.label
    (26-connectivity). When some yaw bin is empty everywhere (any cloud that is not spread over
    every heading) the yaw axis is rotated so that this bin is the last one: no cluster can then
    cross the ±pi wrap and the labels are final. Otherwise labels that touch across the wrap are
    merged. Sparse path for huge boxes: look up the neighbours of every occupied bin in the
    sorted bin keys and take the connected components of that graph. ``bins`` (Bins.of(poses))
    may be passed when already known.
    """
    n = poses.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    if bins is None:
        bins = Bins.of(poses)
    if bins.dense is None:
        return _sparse_labels(bins.kx, bins.ky, bins.kt)
    kt = bins.kt
    empty = np.flatnonzero(np.bincount(kt, minlength=YAW_BINS) == 0)
    if empty.size == 0:
        return _dense_labels(bins.kx - bins.x0, bins.ky - bins.y0, kt, bins.nx, bins.ny)
    shift = int(empty[0]) + 1          # yaw bin empty[0] becomes the last one (35)
    kt = np.take((np.arange(YAW_BINS) - shift) % YAW_BINS, kt)
    nt = int(kt.max()) + 1             # only the yaw bins in use
    flat = bins.dense - bins.kt        # = (x, y) cell * 36
    if nt != YAW_BINS:
        flat //= YAW_BINS
        flat *= nt
    flat += kt
    grid = np.zeros((bins.nx, bins.ny, nt), dtype=bool)
    grid.ravel()[flat] = True
    lab, count = ndimage.label(grid, structure=_STRUCTURE)
    labels = np.take(lab.ravel(), flat)
    labels -= 1
    return labels, int(count)


def _dense_labels(ix, iy, kt, nx, ny) -> Tuple[np.ndarray, int]:
    grid = np.zeros((nx, ny, YAW_BINS), dtype=bool)
    grid[ix, iy, kt] = True
    lab, count = ndimage.label(grid, structure=_STRUCTURE)
    labels = lab[ix, iy, kt].astype(np.int64) - 1
    if count <= 1:                     # one cluster (e.g. a uniform cloud): nothing to merge
        return labels, int(count)
    first, last = lab[:, :, 0], np.pad(lab[:, :, -1], 1)
    src, dst = [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            other = last[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
            touch = (first > 0) & (other > 0)
            src.append(first[touch])
            dst.append(other[touch])
    src, dst = np.concatenate(src), np.concatenate(dst)
    if np.any(src != dst):
        graph = coo_matrix((np.ones(src.size, dtype=np.int8), (src - 1, dst - 1)),
                           shape=(count, count)).tocsr()
        count, merged = connected_components(graph, directed=False)
        labels = merged[labels].astype(np.int64)
    return labels, int(count)


def _sparse_labels(kx, ky, kt) -> Tuple[np.ndarray, int]:
    keys = _pack(kx, ky, kt)
    uniq, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    k = uniq.size
    bx, by, bt = kx[first], ky[first], kt[first]
    src, dst = [], []
    for dx, dy, dt in _NEIGHBOURS:
        nk = _pack(bx + dx, by + dy, (bt + dt) % YAW_BINS)
        pos = np.searchsorted(uniq, nk)
        pos[pos >= k] = 0
        found = uniq[pos] == nk
        src.append(np.flatnonzero(found))
        dst.append(pos[found])
    src, dst = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(k, k)).tocsr()
    count, bin_label = connected_components(graph, directed=False)
    return bin_label[inverse.ravel()].astype(np.int64), int(count)


def circular_mean(angles: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Weighted circular mean [rad] of angles: atan2(Σ w sin, Σ w cos)."""
    w = np.ones_like(angles) if weights is None else weights
    return float(math.atan2(float(np.dot(w, np.sin(angles))), float(np.dot(w, np.cos(angles)))))


def weighted_stats(poses: np.ndarray, weights: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Weighted mean (3,) and covariance (3, 3) of poses, as upstream's pf_cluster_stats.

    The yaw mean is circular; the yaw variance is the circular one, −2·ln R with R the mean
    resultant length (the weights are normalised first, so a cluster's spread does not depend
    on its share of the weight, unlike upstream #1160). x–yaw and y–yaw terms are 0 as upstream.
    """
    total = float(weights.sum())
    mean = np.zeros(3)
    cov = np.zeros((3, 3))
    if total <= 0.0 or poses.shape[0] == 0:
        return mean, cov
    w = weights / total
    mean[:2] = w @ poses[:, :2]
    c, s = float(w @ np.cos(poses[:, 2])), float(w @ np.sin(poses[:, 2]))
    mean[2] = math.atan2(s, c)
    d = poses[:, :2] - mean[:2]
    cov[:2, :2] = (d * w[:, None]).T @ d
    resultant = min(1.0, math.hypot(c, s))
    cov[2, 2] = -2.0 * math.log(resultant) if resultant > 0.0 else math.inf
    return mean, cov


@dataclass
class Estimate:
    """Pose estimate of the filter (map frame).

    mean, cov: of the heaviest cluster (cov: x, y, yaw; x-y block and yaw variance).
    weight: that cluster's share of the total weight.
    set_mean, set_cov: of the whole particle set (what upstream publishes as covariance).
    clusters: number of clusters.
    """

    mean: np.ndarray
    cov: np.ndarray
    weight: float
    set_mean: np.ndarray
    set_cov: np.ndarray
    clusters: int


def _stats_from_sums(w, sx, sy, sc, ss, sxx, sxy, syy) -> Tuple[np.ndarray, np.ndarray]:
    """Mean and covariance from weighted sums (w = Σw, sx = Σw·x, sc = Σw·cos yaw, ...)."""
    mean = np.zeros(3)
    cov = np.zeros((3, 3))
    if w <= 0.0:
        return mean, cov
    mean[0], mean[1] = sx / w, sy / w
    mean[2] = math.atan2(ss, sc)
    cov[0, 0] = max(0.0, sxx / w - mean[0] * mean[0])
    cov[1, 1] = max(0.0, syy / w - mean[1] * mean[1])
    cov[0, 1] = cov[1, 0] = sxy / w - mean[0] * mean[1]
    resultant = min(1.0, math.hypot(sc, ss) / w)
    cov[2, 2] = -2.0 * math.log(resultant) if resultant > 0.0 else math.inf
    return mean, cov


def estimate(poses: np.ndarray, weights: np.ndarray, bins: Optional[Bins] = None) -> Estimate:
    """Heaviest-cluster mean/covariance and whole-set statistics of a weighted particle set.

    The clusters' weights come from one np.bincount; the heaviest cluster's and the whole set's
    weighted sums (x, y, cos, sin, x², xy, y²) from one (2, N) @ (N, 7) product. Positions are
    taken relative to the weighted centre first, so the covariances lose no precision far from
    the map origin. ``bins`` (Bins.of(poses)) may be passed when already known.
    """
    labels, count = cluster_labels(poses, bins)
    total = float(weights.sum())
    if count == 0 or total <= 0.0:
        mean, cov = weighted_stats(poses, weights)
        return Estimate(mean, cov, 0.0, mean, cov, count)
    n = poses.shape[0]
    w = np.empty((2, n))
    np.divide(weights, total, out=w[0])
    if count == 1:
        best, share = 0, 1.0
        w[1] = w[0]
    else:
        cluster_w = np.bincount(labels, weights=w[0], minlength=count)
        best = int(np.argmax(cluster_w))
        share = float(cluster_w[best])
        np.multiply(w[0], labels == best, out=w[1])
    centre = w[0] @ poses[:, :2]
    f = np.empty((n, 7))
    np.subtract(poses[:, 0], centre[0], out=f[:, 0])
    np.subtract(poses[:, 1], centre[1], out=f[:, 1])
    np.cos(poses[:, 2], out=f[:, 2])
    np.sin(poses[:, 2], out=f[:, 3])
    np.multiply(f[:, 0], f[:, 0], out=f[:, 4])
    np.multiply(f[:, 0], f[:, 1], out=f[:, 5])
    np.multiply(f[:, 1], f[:, 1], out=f[:, 6])
    sums = w @ f                      # row 0: the whole set, row 1: the heaviest cluster
    sums_set = (float(w[0].sum()),) + tuple(float(v) for v in sums[0])
    sums_best = (share,) + tuple(float(v) for v in sums[1])
    mean, cov = _stats_from_sums(*sums_best)
    set_mean, set_cov = _stats_from_sums(*sums_set)
    mean[:2] += centre
    set_mean[:2] += centre
    return Estimate(mean, cov, share, set_mean, set_cov, count)
