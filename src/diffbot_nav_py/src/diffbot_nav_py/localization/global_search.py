"""Global pose search: where on the map does a stitched 360° set of scan points fit best?

What
    :func:`.scan_stitching.stitch_scans` puts the scans of a turn on the spot (each with the odometry pose it was
    taken at) into one point set in the frame of a reference odometry pose, thinned to one point
    per voxel. :class:`GlobalSearch` scores every pose on the map for such a point set and returns
    the ranked, distinct candidate poses (:class:`.candidates.Candidate`) with a covariance each. No ROS.

How (Olson 2009, "Real-time correlative scan matching"; Hess et al. 2016, "Real-time loop
closure in 2D LIDAR SLAM", section V)
    *Score.* The likelihood field ``L = exp(-d² / 2σ²)`` (d: distance from a cell centre to the
    nearest occupied cell centre, :func:`diffbot_nav_py.grid.distance_field`; ``L = 0`` beyond
    ``max_dist``). score(pose) = mean over the points of L in the cell the transformed point falls
    in (0 off the map). The search space: the robot's cell is any FREE cell (pose at the cell
    centre) and its heading any of ``n = ceil(2π / angular_step)`` headings ``h · 2π / n``; a
    point p then lands in the robot's cell plus ``floor(R(θ) p / resolution + 0.5)`` per axis,
    which is exactly where :meth:`GlobalSearch.score` puts it for that pose.

    *Bounds* (:mod:`.bounds`). Once per map a max-pyramid of the field and a pyramid of the
    free cells; a node (a block of 2^k x 2^k robot cells, a group of consecutive headings) is
    bounded by the sum over the points of the field's maximum over the window every leaf of the
    node reads, so no leaf scores above its node's bound.

    *Branch and bound, best-first in batches.* All nodes are evaluated as numpy arrays, one level
    at a time: a batch gathers ``P[node origin + point offset]`` for (nodes x points) at once. A
    pool holds every evaluated, not yet expanded node with its bound. Rounds lower a threshold t
    from the largest bound in steps of 0.05: each round expands, level by level down to the
    leaves, every pooled node with bound >= t; children below t go back to the pool. After a
    round every leaf with score >= t is known, and none below t has been looked at, so leaves
    arrive in decreasing score order: the first leaf is the exact optimum over the discretised
    space, and greedy non-maximum suppression (:class:`.candidates.SuppressionZones`) over the leaves in that order (ties by heading,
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

    *Covariance* (:func:`.candidates.peak_covariance`): score-weighted second moments of the
    leaf poses around the candidate, floored at (resolution, resolution, angular_step)²: the
    width of the top of the score peak, not a calibrated probability.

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
from typing import Dict, List, Optional, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.grid import GridInfo, distance_field

from .bounds import CHUNK, FieldPyramid, PreparedPoints, or_pyramid, prepare
from .candidates import Candidate, SuppressionZones, peak_covariance, peak_window

__all__ = ["GlobalSearch"]

_TOL = 1e-5                  # float32 sums: a bound may come out this much below a leaf it covers
_ROUND_STEP = 0.05           # threshold decrement per round (score units)
_MIN_SCORE = 1e-3            # poses explaining less than this (mean L) are never candidates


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
        self._field = FieldPyramid(self.likelihood, info.resolution, self.levels, max_point_range)
        self._free_pyr = or_pyramid(self.free, self.levels)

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
        step = max(1, CHUNK // n)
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

    def _prepare(self, pts: np.ndarray, angular_step: Optional[float]) -> PreparedPoints:
        """The point set made ready for a search (:func:`.bounds.prepare`)."""
        return prepare(self._field, pts, angular_step)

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
            fpyr = or_pyramid(self.free & box, self.levels)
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

        zones = SuppressionZones((H, W), res, nh, step, G, ngroups, min_separation, min_angle_separation)
        excluded = zones.excluded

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
                    if zones:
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
            alive = ~zones.leaves_in_zones(la, lr, lc)
            while len(zones) < max_candidates:
                idx = np.flatnonzero(alive)
                if idx.size == 0:
                    break
                i = idx[0]
                if best_score is None:
                    best_score = float(lb[i])
                if lb[i] < max(keep_ratio * best_score, _MIN_SCORE) - _TOL:
                    break
                zones.accept(int(la[i]), int(lr[i]), int(lc[i]), float(lb[i]))
                alive &= ~zones.leaves_in_zones(la, lr, lc, [(int(la[i]), int(lr[i]), int(lc[i]))])
            if len(zones) >= max_candidates:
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
        dr, dc, dh = peak_window()
        for h, row, col, _ in zones.accepted:
            # the score surface around the leaf: leaves within +/- COV_HALF cells and steps
            s = evaluate(0, (h + dh) % nh, row + dr, col + dc)
            x, y = info.cell_to_world(col, row)
            yaw = float(wrap_angle(h * step))
            exact = float(self.score(pts, [(float(x), float(y), yaw)])[0])
            offsets_m = np.stack([dc * res, dr * res, dh * step], axis=-1)
            cov = peak_covariance(s, offsets_m, (res * res, res * res, step * step))
            out.append(Candidate(float(x), float(y), yaw, exact, cov))
        return out
