"""Correlative scan-to-submap matching for the graph SLAM (Olson 2009; open_karto's ScanMatcher).

What
    :meth:`CorrelativeMatcher.match` finds the pose of the robot whose scan points (base frame)
    best fit a submap (the hit points of other scans, in the map frame), searching a square of
    ``dimension`` metres around a prior pose and ± ``angle_offset`` around its heading. It
    returns the pose, the response (mean smeared-hit value at the points, 0…1, karto's
    "response") and a covariance from the response surface.

How
    *Submap.* The reference points within reach of the searched poses are rasterised at
    ``resolution``; the smeared grid is the likelihood field ``exp(-d² / 2σ²)`` (σ =
    ``smear_deviation``, cut at 3σ) of :class:`diffbot_nav_py.localization.global_search.GlobalSearch`,
    which owns the field, its max-pyramid and the branch-and-bound search: the matcher builds
    one on the submap (every cell allowed as a robot cell) and calls its ``search`` with
    ``region`` = the search window and ``angular_step`` = ``angle_resolution``, so the coarse
    optimum over the discretised window (cell centres x heading steps) is exact without
    scoring every pose (multi-resolution, branch and bound).
    *Refinement.* From that optimum, a local maximisation of the bilinearly interpolated
    field, with karto's odometry penalty: the response is multiplied by
    ``max(1 - 0.2 d²/distance_variance_penalty, minimum_distance_penalty)`` and likewise for the
    heading (so among equal fits the one nearer the prior wins); Nelder-Mead over (x, y, yaw)
    scaled to a cell and a heading step, from the coarse optimum.
    *Covariance* (karto's ComputePositionalCovariance / ComputeAngularCovariance): the response
    over the whole window's cells at the found heading, and over the headings at the found
    position; every pose scoring within 0.1 of the best counts, weighted by its response, in
    the second moments about the found pose; floored at (resolution / 2)² and (angle step / 2)².
    The sequential match's heading variance is then, as open_karto's fine pass computes it,
    the same moment over headings within ± half a coarse step at ``fine_angle`` steps (floor
    ``fine_angle``²), unless the coarse sweep was not single-peaked (:meth:`_heading_variance`).
    A wall seen alone (a corridor) leaves the response flat along it: the covariance is long
    along the wall and narrow across. A look-alike place inside the window gives the same.
No ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage, optimize

from diffbot_base.geometry import transform_points, wrap_angle
from diffbot_nav_py.grid import GridInfo, trace_rays
from diffbot_nav_py.localization.global_search import GlobalSearch

__all__ = ["CorrelativeMatcher", "Match"]

_COV_DROP = 0.1         # poses within this response of the best enter the covariance (karto)
_MIN_KNOWN = 0.5        # masked mean: divided by at least this share of the points


def _floored(cov: np.ndarray, resolution: float, angle_resolution: float) -> np.ndarray:
    """The covariance with its position part's eigenvalues floored at (resolution / 2)² (the
    best cells on a diagonal line give a singular moment matrix, flooring only its diagonal
    leaves it singular) and the heading variance at (angle step / 2)²."""
    out = cov.copy()
    w, v = np.linalg.eigh(cov[:2, :2])
    out[:2, :2] = (v * np.maximum(w, (resolution / 2) ** 2)) @ v.T
    out[2, 2] = max(cov[2, 2], (angle_resolution / 2) ** 2)
    return out


@dataclass(frozen=True)
class Match:
    pose: np.ndarray          # (3,) robot pose in the map frame
    response: float           # 0…1, mean smeared value at the points (after refinement)
    covariance: np.ndarray    # (3, 3) x, y, yaw
    coarse_response: float    # the branch-and-bound optimum's response (no penalty)


class CorrelativeMatcher:
    """A search configuration (window, grid, smear); :meth:`match` runs one search."""

    def __init__(self, dimension: float, resolution: float, smear_deviation: float,
                 angle_offset: float, angle_resolution: float, fine_angle: float = math.radians(0.2),
                 distance_variance_penalty: float = 0.09, angle_variance_penalty: float = math.radians(20) ** 2,
                 minimum_distance_penalty: float = 0.5, minimum_angle_penalty: float = 0.9,
                 use_penalty: bool = True) -> None:
        if not (dimension > 0 and resolution > 0 and smear_deviation > 0 and angle_resolution > 0):
            raise ValueError("search dimension, resolution, smear and angle resolution must be > 0")
        self.half = dimension / 2.0
        self.resolution = float(resolution)
        self.sigma = float(smear_deviation)
        self.angle_offset = float(angle_offset)
        self.angle_resolution = float(angle_resolution)
        self.fine_angle = float(fine_angle)
        self.dvp, self.avp = float(distance_variance_penalty), float(angle_variance_penalty)
        self.min_dp, self.min_ap = float(minimum_distance_penalty), float(minimum_angle_penalty)
        self.use_penalty = bool(use_penalty)
        self.last_search: GlobalSearch | None = None

    # submap --------------------------------------------------------------------------------
    def submap(self, reference: np.ndarray, prior, reach: float) -> GlobalSearch | None:
        """The search object over the reference points (M, 2, map frame) near ``prior``."""
        ref = np.asarray(reference, float).reshape(-1, 2)
        extent = self.half + reach + 4 * self.sigma
        near = (np.abs(ref[:, 0] - prior[0]) <= extent) & (np.abs(ref[:, 1] - prior[1]) <= extent)
        ref = ref[near]
        if len(ref) == 0:
            return None
        res = self.resolution
        pad = 4 * self.sigma + 2 * res
        lo = np.minimum(ref.min(axis=0), np.asarray(prior[:2]) - self.half) - pad
        hi = np.maximum(ref.max(axis=0), np.asarray(prior[:2]) + self.half) + pad
        width, height = (int(v) for v in np.ceil((hi - lo) / res))
        info = GridInfo(res, width, height, float(lo[0]), float(lo[1]))
        cols, rows = info.world_to_cell(ref[:, 0], ref[:, 1])
        occupied = np.zeros(info.shape, dtype=bool)
        ok = info.in_bounds(cols, rows)
        occupied[rows[ok], cols[ok]] = True
        # pyramid levels: a top block about the window's size (a deeper one only costs)
        levels = int(np.clip(math.ceil(math.log2(max(2 * self.half / res, 1.0))) + 1, 1, 8))
        return GlobalSearch(occupied, np.ones(info.shape, dtype=bool), info, sigma=self.sigma,
                            max_dist=max(3 * self.sigma, res), levels=levels, max_point_range=reach + 0.5)

    # scoring -------------------------------------------------------------------------------
    @staticmethod
    def _lookup(search: GlobalSearch, points: np.ndarray, poses: np.ndarray):
        """The points (N, 2, base frame) at each pose (P, 3): their map coordinates (wx, wy)
        and the bilinearly interpolated field there, each (P, N)."""
        info = search.info
        poses = np.atleast_2d(poses)
        c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
        wx = poses[:, 0:1] + c * points[:, 0] - s * points[:, 1]
        wy = poses[:, 1:2] + s * points[:, 0] + c * points[:, 1]
        # field value at cell centres: fractional index = (w - origin) / res - 0.5
        fc = (wx - info.origin_x) / info.resolution - 0.5
        fr = (wy - info.origin_y) / info.resolution - 0.5
        vals = ndimage.map_coordinates(search.likelihood, [fr.ravel(), fc.ravel()], order=1,
                                       mode="constant", cval=0.0)
        return wx, wy, vals.reshape(wx.shape)

    @classmethod
    def _interpolated(cls, search: GlobalSearch, points: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Mean interpolated field at the points, per pose."""
        return cls._lookup(search, points, poses)[2].mean(axis=1)

    def _penalty(self, poses: np.ndarray, prior) -> np.ndarray:
        if not self.use_penalty:
            return np.ones(len(poses))
        d2 = (poses[:, 0] - prior[0]) ** 2 + (poses[:, 1] - prior[1]) ** 2
        a2 = wrap_angle(poses[:, 2] - prior[2]) ** 2
        return (np.maximum(1 - 0.2 * d2 / self.dvp, self.min_dp)
                * np.maximum(1 - 0.2 * a2 / self.avp, self.min_ap))

    def _refine(self, search, points, start, prior):
        start = np.array(start, float)
        scale = np.array([self.resolution, self.resolution, self.angle_resolution])

        def cost(u):
            pose = (start + u * scale)[None]
            return -float(self._interpolated(search, points, pose)[0] * self._penalty(pose, prior)[0])

        # the optimum lies within about a cell and a heading step of the coarse one
        simplex = np.vstack([np.zeros(3), 0.5 * np.eye(3)])
        result = optimize.minimize(cost, np.zeros(3), method="Nelder-Mead",
                                   options=dict(initial_simplex=simplex, xatol=0.02, fatol=1e-6,
                                                maxiter=200))
        u = np.clip(result.x, -1.5, 1.5) if result.fun < cost(np.zeros(3)) else np.zeros(3)
        best = start + u * scale
        best[2] = wrap_angle(best[2])
        return best

    def covariance(self, search: GlobalSearch, points: np.ndarray, pose) -> np.ndarray:
        """Karto's positional and angular covariance of the response around ``pose``."""
        res = self.resolution
        n = int(round(self.half / res))
        offs = np.arange(-n, n + 1) * res
        gx, gy = np.meshgrid(offs, offs, indexing="xy")
        grid = np.column_stack([pose[0] + gx.ravel(), pose[1] + gy.ravel(), np.full(gx.size, pose[2])])
        s = search.score(points, grid)
        best = s.max()
        w = np.where(s >= best - _COV_DROP, s, 0.0)
        cov = np.zeros((3, 3))
        if w.sum() > 0:
            dx, dy = grid[:, 0] - pose[0], grid[:, 1] - pose[1]
            cov[0, 0] = (w * dx * dx).sum() / w.sum()
            cov[1, 1] = (w * dy * dy).sum() / w.sum()
            cov[0, 1] = cov[1, 0] = (w * dx * dy).sum() / w.sum()
        na = max(int(round(self.angle_offset / self.angle_resolution)), 1)
        da = np.arange(-na, na + 1) * self.angle_resolution
        sweep = np.column_stack([np.full(da.size, pose[0]), np.full(da.size, pose[1]), pose[2] + da])
        sa = search.score(points, sweep)
        wa = np.where(sa >= sa.max() - _COV_DROP, sa, 0.0)
        cov[2, 2] = (wa * da * da).sum() / wa.sum() if wa.sum() > 0 else self.angle_offset ** 2
        return _floored(cov, res, self.angle_resolution)

    def _heading_variance(self, response, pose, coarse_variance: float) -> float:
        """open_karto's heading variance (ComputeAngularCovariance of its fine pass): headings
        within ± half a coarse step of ``pose`` at ``fine_angle`` steps, at its position; the
        response-weighted second moment about its heading of those within 0.1 of the best,
        floored at ``fine_angle``². Kept only where the coarse sweep was single-peaked (its
        variance within one coarse step²): a 57° view that leaves the heading flat over the
        coarse sweep keeps the coarse variance."""
        if coarse_variance > self.angle_resolution ** 2:
            return coarse_variance
        n = max(int(round(0.5 * self.angle_resolution / self.fine_angle)), 1)
        da = np.arange(-n, n + 1) * self.fine_angle
        sweep = np.column_stack([np.full(da.size, pose[0]), np.full(da.size, pose[1]), pose[2] + da])
        s = response(sweep)
        w = np.where(s >= s.max() - _COV_DROP, s, 0.0)
        if not w.sum() > 0:
            return coarse_variance
        return max(float((w * da * da).sum() / w.sum()), self.fine_angle ** 2)

    @staticmethod
    def known_mask(search: GlobalSearch, rays) -> np.ndarray:
        """Cells of the submap its scans observed: crossed by or ending a ray ((origins (R, 2),
        ends (R, 2)), map frame), grown by one cell."""
        info = search.info
        origins, ends = (np.asarray(a, float).reshape(-1, 2) for a in rays)
        known = np.zeros(info.shape, dtype=bool)
        if len(ends):
            cols, rows, _ = trace_rays(info, origins[:, 0], origins[:, 1], ends[:, 0], ends[:, 1])
            known[rows, cols] = True
            c, r = info.world_to_cell(ends[:, 0], ends[:, 1])
            ok = info.in_bounds(c, r)
            known[r[ok], c[ok]] = True
        return ndimage.binary_dilation(known, iterations=1)

    def _masked_interpolated(self, search, known, points, poses):
        """As :meth:`_interpolated`, the mean over the points on ``known`` cells only (divided
        by at least half the points)."""
        info = search.info
        wx, wy, vals = self._lookup(search, points, poses)
        col, row = info.world_to_cell(wx, wy)
        ok = info.in_bounds(col, row)
        k = np.zeros(wx.shape)
        k[ok] = known[row[ok], col[ok]]
        return (vals * k).sum(axis=1) / np.maximum(k.sum(axis=1), _MIN_KNOWN * points.shape[0])

    def _surface(self, search, known, pts, prior):
        """Masked response of every (heading, cell) of the window: (poses (A, Y, X, 3), scores)."""
        info = search.info
        res = info.resolution
        n = int(round(self.half / res))
        offs = np.arange(-n, n + 1)
        na = int(round(self.angle_offset / self.angle_resolution))
        angles = prior[2] + np.arange(-na, na + 1) * self.angle_resolution
        pc, pr = (int(v) for v in info.world_to_cell(prior[0], prior[1]))
        ca, sa = np.cos(angles)[:, None], np.sin(angles)[:, None]
        dxc = np.floor((ca * pts[:, 0] - sa * pts[:, 1]) / res + 0.5).astype(np.intp)   # (A, N)
        dyr = np.floor((sa * pts[:, 0] + ca * pts[:, 1]) / res + 0.5).astype(np.intp)
        H, W = info.shape
        cols = pc + offs[None, None, :, None] + dxc[:, None, None, :]                  # (A, 1, X, N)
        rows = pr + offs[None, :, None, None] + dyr[:, None, None, :]                  # (A, Y, 1, N)
        ok = (cols >= 0) & (cols < W) & (rows >= 0) & (rows < H)
        flat = np.where(ok, np.clip(rows, 0, H - 1) * W + np.clip(cols, 0, W - 1), 0)
        L = search.likelihood.ravel()[flat] * ok
        K = known.ravel()[flat] & ok
        score = (L * K).sum(axis=-1) / np.maximum(K.sum(axis=-1), _MIN_KNOWN * len(pts))
        cx, cy = info.cell_to_world(pc + offs, pr + offs)
        A, Y, X = score.shape
        poses = np.empty((A, Y, X, 3))
        poses[..., 0] = cx[None, None, :]
        poses[..., 1] = cy[None, :, None]
        poses[..., 2] = angles[:, None, None]
        return poses, score

    def match_window(self, points, reference, rays, prior) -> Match | None:
        """Exhaustive search of the window (sequential matching): every cell and heading
        scored, points that land on cells the submap never observed left out of the mean (a
        scan that sees a wall farther than the submap did is not pulled back onto the part
        seen before); odometry penalty; refinement; covariance from the same surface."""
        pts = np.asarray(points, float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        prior = np.asarray(prior, float)
        if len(pts) == 0:
            return None
        reach = float(np.hypot(pts[:, 0], pts[:, 1]).max())
        search = self.submap(reference, prior, reach)
        if search is None:
            return None
        known = self.known_mask(search, rays)
        poses, score = self._surface(search, known, pts, prior)
        flat_poses = poses.reshape(-1, 3)
        penalised = score.ravel() * self._penalty(flat_poses, prior)
        i = int(np.argmax(penalised))
        coarse = flat_poses[i]
        start = np.array(coarse, float)
        scale = np.array([self.resolution, self.resolution, self.angle_resolution])

        def cost(u):
            pose = (start + u * scale)[None]
            return -float(self._masked_interpolated(search, known, pts, pose)[0] * self._penalty(pose, prior)[0])

        simplex = np.vstack([np.zeros(3), 0.5 * np.eye(3)])
        result = optimize.minimize(cost, np.zeros(3), method="Nelder-Mead",
                                   options=dict(initial_simplex=simplex, xatol=0.02, fatol=1e-6, maxiter=200))
        u = np.clip(result.x, -1.5, 1.5) if result.fun < cost(np.zeros(3)) else np.zeros(3)
        pose = start + u * scale
        pose[2] = wrap_angle(pose[2])
        # karto's covariance over the surface: positions at the best heading, headings at the best cell
        if not penalised[i] > 0:
            return None
        a, y, x = np.unravel_index(i, score.shape)
        cov = np.zeros((3, 3))
        s_xy = score[a]
        w = np.where(s_xy >= score[a, y, x] - _COV_DROP, s_xy, 0.0)
        dx, dy = poses[a, ..., 0] - coarse[0], poses[a, ..., 1] - coarse[1]
        cov[0, 0] = (w * dx * dx).sum() / w.sum()
        cov[1, 1] = (w * dy * dy).sum() / w.sum()
        cov[0, 1] = cov[1, 0] = (w * dx * dy).sum() / w.sum()
        s_a = score[:, y, x]
        wa = np.where(s_a >= score[a, y, x] - _COV_DROP, s_a, 0.0)
        da = poses[:, y, x, 2] - coarse[2]
        cov[2, 2] = (wa * da * da).sum() / wa.sum()
        cov = _floored(cov, self.resolution, self.angle_resolution)
        cov[2, 2] = self._heading_variance(lambda p: self._masked_interpolated(search, known, pts, p),
                                           pose, cov[2, 2])
        response = float(self._masked_interpolated(search, known, pts, pose[None])[0])
        self.last_search = search
        return Match(pose, response, cov, float(score.ravel()[i]))

    # search --------------------------------------------------------------------------------
    def match(self, points, reference, prior, search: GlobalSearch | None = None) -> Match | None:
        """Best pose of ``points`` (N, 2, base frame) against ``reference`` (M, 2, map frame)
        within the window around ``prior`` (x, y, yaw); None if nothing to match."""
        pts = np.asarray(points, float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        prior = np.asarray(prior, float)
        if len(pts) == 0:
            return None
        reach = float(np.hypot(pts[:, 0], pts[:, 1]).max())
        if search is None:
            search = self.submap(reference, prior, reach)
        if search is None:
            return None
        self.last_search = search
        cands = search.search(pts, max_candidates=1, keep_ratio=1.0, angular_step=self.angle_resolution,
                              region=(prior[0], prior[1], prior[2], self.half, self.angle_offset))
        if not cands:
            return None
        coarse = np.array([cands[0].x, cands[0].y, cands[0].yaw])
        pose = self._refine(search, pts, coarse, prior)
        response = float(self._interpolated(search, pts, pose[None])[0])
        cov = self.covariance(search, pts, pose)
        return Match(pose, response, cov, float(cands[0].score))


def to_map(points: np.ndarray, pose) -> np.ndarray:
    """Base-frame points (N, 2) in the map frame at ``pose``."""
    return transform_points(np.asarray(points, float).reshape(-1, 2), pose)
