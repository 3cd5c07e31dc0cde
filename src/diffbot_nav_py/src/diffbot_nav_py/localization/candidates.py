"""The global search's results: candidate poses, the zones that keep them distinct, their covariance.

*Distinct places.* Leaves (robot cell, heading) arrive in decreasing score order; greedy
non-maximum suppression over them (ties by heading, row, column) accepts a leaf unless it lies
within ``min_separation`` metres AND ``min_angle_separation`` of an accepted one (both
inclusive). :class:`SuppressionZones` keeps the accepted leaves and, per level of the search, a
raster of the nodes whose every leaf lies in an accepted candidate's zone, which the search
then drops without expanding them (otherwise the thousands of good poses around the best one
would be expanded for nothing).

*Covariance* (:func:`peak_covariance`). Score-weighted second moments of the leaf poses within
±8 cells and ±8 heading steps of the candidate, every second one (9 x 9 x 9 poses,
:func:`peak_window`), with weights = score minus 90 % of the window's best (the top of the
peak), floored in the matrix sense at diag(resolution², resolution², angular_step²), so it is
positive definite. It describes the width of the top of the score peak: at the floor (0.05 m,
~1°) in a room seen all round at 0.05 m cells; along a featureless corridor it reaches the
window (std ~0.25 m along, the floor across). It is not a calibrated probability. No ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle

__all__ = ["COV_HALF", "Candidate", "SuppressionZones", "peak_covariance", "peak_window"]

COV_HALF = 8                 # covariance window: +/- cells and +/- heading steps ...
_COV_STRIDE = 2              # ... every second one (9 x 9 x 9 leaves)
_COV_DROP = 0.1              # weights: score minus 90 % of the window's best (the peak's top)
_ZONE_CELLS = 1 << 25        # largest suppression-zone raster per level (bools)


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


class SuppressionZones:
    """The accepted leaves (heading, row, col, score) of one search and their suppression zones.

    A leaf is "within" an accepted one at distance <= ``min_separation`` and heading difference
    <= ``min_angle_separation`` (a hair of slack, so that poses exactly that far apart count as
    within). ``G``, ``ngroups``: heading group size and count per level; ``nh`` headings of
    ``step`` [rad]; (H, W) cells of ``resolution``."""

    def __init__(self, shape: Tuple[int, int], resolution: float, nh: int, step: float,
                 G: Sequence[int], ngroups: Sequence[int], min_separation: float,
                 min_angle_separation: float) -> None:
        self.H, self.W = shape
        self.nh, self.step, self.G, self.ngroups = nh, step, G, ngroups
        self.accepted: List[Tuple[int, int, int, float]] = []      # (h, row, col, score)
        self.sep2 = (min_separation / resolution) ** 2 * (1 + 1e-9)    # in cells^2
        self.ang_steps = min_angle_separation / step * (1 + 1e-9)    # in heading steps
        self.ang_rad = min_angle_separation * (1 + 1e-9)
        self.half_turn = nh // 2
        self.sep_cells = math.sqrt(self.sep2)
        # per level k >= 1 a raster over (heading group, block row, block col) of the nodes
        # entirely inside accepted candidates' zones, marked on acceptance; leaves are left to the NMS
        self.zones: List[Optional[np.ndarray]] = [None] * len(G)

    def __len__(self) -> int:
        return len(self.accepted)

    def accept(self, h: int, r: int, c: int, score: float) -> None:
        self.accepted.append((h, r, c, score))
        self._mark(h, r, c)

    def leaves_in_zones(self, a, r, c, zones=None) -> np.ndarray:
        """True for the leaves (heading a, row r, col c) within the zone of an accepted leaf
        (of ``zones``: (h, row, col) triples, default every accepted one)."""
        out = np.zeros(np.shape(a), dtype=bool)
        for h0, r0, c0, *_ in (self.accepted if zones is None else zones):
            dr, dc = r - r0, c - c0
            out |= ((dr * dr + dc * dc) <= self.sep2) & (np.abs(wrap_angle((a - h0) * self.step)) <= self.ang_rad)
        return out

    def excluded(self, k: int, a, r, c) -> np.ndarray:
        """True where every leaf of the level-k node lies in an accepted candidate's zone."""
        out = np.zeros(a.size, dtype=bool)
        if not self.accepted or a.size == 0 or k == 0:
            return out
        if self.zones[k] is not None:
            return self.zones[k][a, r >> k, c >> k]
        for h0, r0, c0, _ in self.accepted:
            out |= self._node_inside(k, a, r, c, h0, r0, c0)
        return out

    def _node_inside(self, k, a, r, c, h0, r0, c0):
        G, nh, half_turn = self.G, self.nh, self.half_turn
        size = (1 << k) - 1
        first = a * G[k]
        last = np.minimum(first + G[k], nh) - 1
        dr = np.maximum(np.abs(r - r0), np.abs(r + size - r0))
        dc = np.maximum(np.abs(c - c0), np.abs(c + size - c0))
        d0 = (first - h0 + half_turn) % nh - half_turn        # heading steps, wrapped
        d1 = d0 + (last - first)
        return ((dr * dr + dc * dc) <= self.sep2) & (d0 >= -self.ang_steps) & (d1 <= self.ang_steps)

    def _mark(self, h0, r0, c0) -> None:
        G, ngroups, nh, half_turn = self.G, self.ngroups, self.nh, self.half_turn
        H, W, sep2, sep_cells, ang_steps = self.H, self.W, self.sep2, self.sep_cells, self.ang_steps
        for k in range(1, len(G)):
            B = 1 << k
            shape = (ngroups[k], -(-H // B), -(-W // B))
            if shape[0] * shape[1] * shape[2] > _ZONE_CELLS:
                continue                                       # excluded() loops instead
            if self.zones[k] is None:
                self.zones[k] = np.zeros(shape, dtype=bool)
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
                self.zones[k][np.ix_(groups[head], rows, cols)] |= pos[None, :, :]


def peak_window() -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, heading steps) offsets of the leaves the covariance is taken over."""
    d = np.arange(-COV_HALF, COV_HALF + 1, _COV_STRIDE)
    return tuple(x.ravel() for x in np.meshgrid(d, d, d, indexing="ij"))


def peak_covariance(s: np.ndarray, offsets: np.ndarray, floor) -> np.ndarray:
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
