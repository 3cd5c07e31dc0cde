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
from typing import Tuple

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
# half of the 26 neighbour offsets: the graph is undirected, so each touching pair is found once
_NEIGHBOURS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if d > (0, 0, 0)])


def bin_indices(poses: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kx, ky, kyaw) bin numbers of (N, 3) poses; kyaw in [0, 36)."""
    kx = np.floor(poses[:, 0] / BIN_XY).astype(np.int64)
    ky = np.floor(poses[:, 1] / BIN_XY).astype(np.int64)
    kt = np.floor(poses[:, 2] / BIN_YAW).astype(np.int64) % YAW_BINS
    return kx, ky, kt


def _pack(kx, ky, kt) -> np.ndarray:
    return (kx + _OFFSET) * _SHIFT_X + (ky + _OFFSET) * _SHIFT_Y + kt


def bin_keys(poses: np.ndarray) -> np.ndarray:
    """One int64 key per pose naming its histogram bin."""
    return _pack(*bin_indices(poses))


def count_bins(poses: np.ndarray) -> int:
    """Number of non-empty bins (upstream's kd-tree leaf count)."""
    return int(np.unique(bin_keys(poses)).size) if len(poses) else 0


DENSE_LIMIT = 400_000  # bins in the bounding box up to which clustering labels a dense grid


def cluster_labels(poses: np.ndarray) -> Tuple[np.ndarray, int]:
    """Cluster number of every pose and the number of clusters (touching bins merge).

    Dense path: label the bounding box of the occupied bins (x, y, all 36 yaw bins) with
    scipy.ndimage.label (26-connectivity), then merge labels that touch across the yaw wrap.
    Sparse path for huge boxes: look up the neighbours of every occupied bin in the sorted
    bin keys and take the connected components of that graph.
    """
    n = poses.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    kx, ky, kt = bin_indices(poses)
    x0, y0 = int(kx.min()), int(ky.min())
    nx, ny = int(kx.max()) - x0 + 1, int(ky.max()) - y0 + 1
    if nx * ny * YAW_BINS <= DENSE_LIMIT:
        return _dense_labels(kx - x0, ky - y0, kt, nx, ny)
    return _sparse_labels(kx, ky, kt)


def _dense_labels(ix, iy, kt, nx, ny) -> Tuple[np.ndarray, int]:
    grid = np.zeros((nx, ny, YAW_BINS), dtype=bool)
    grid[ix, iy, kt] = True
    lab, count = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    first, last = lab[:, :, 0], np.pad(lab[:, :, -1], 1)
    src, dst = [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            other = last[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
            touch = (first > 0) & (other > 0)
            src.append(first[touch])
            dst.append(other[touch])
    src, dst = np.concatenate(src), np.concatenate(dst)
    labels = lab[ix, iy, kt].astype(np.int64) - 1
    if src.size:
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


def estimate(poses: np.ndarray, weights: np.ndarray) -> Estimate:
    """Heaviest-cluster mean/covariance and whole-set statistics of a weighted particle set.

    All clusters' weighted sums come from one np.bincount each (x, y, cos, sin, x², xy, y²);
    positions are taken relative to the weighted centre first, so the covariances lose no
    precision far from the map origin.
    """
    labels, count = cluster_labels(poses)
    total = float(weights.sum())
    if count == 0 or total <= 0.0:
        mean, cov = weighted_stats(poses, weights)
        return Estimate(mean, cov, 0.0, mean, cov, count)
    w = weights / total
    centre = w @ poses[:, :2]
    x = poses[:, 0] - centre[0]
    y = poses[:, 1] - centre[1]
    wc = w * np.cos(poses[:, 2])
    ws = w * np.sin(poses[:, 2])
    wx, wy = w * x, w * y
    sums = [np.bincount(labels, weights=v, minlength=count)
            for v in (w, wx, wy, wc, ws, wx * x, wx * y, wy * y)]
    best = int(np.argmax(sums[0]))
    mean, cov = _stats_from_sums(*(float(v[best]) for v in sums))
    set_mean, set_cov = _stats_from_sums(*(float(v.sum()) for v in sums))
    mean[:2] += centre
    set_mean[:2] += centre
    return Estimate(mean, cov, float(sums[0][best]), set_mean, set_cov, count)
