"""gmapping-style scan matcher, vectorised over particles, candidate poses and beams.

For each particle a *score field* and a *likelihood field* are built on a window of its map
around the scan: for every cell, the nearest occupied cell within ``kernelSize`` cells at
distance d gives score ``exp(-d²/sigma)`` and log-likelihood ``-d²/lsigma``; with none, score 0
and log-likelihood ``nullLikelihood/lsigma`` (gmapping's -0.5/lsigma). Fields are sampled at the
beam end points by bilinear interpolation, so the score is continuous in the pose. The pose is
refined by gmapping's hill climbing: try ±lstep in x, ±lstep in y, ±astep in yaw (map frame),
move to the best improvement, otherwise halve the steps; stop after ``iterations`` halvings
without improvement. Everything runs for all particles at once.

"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from diffbot_base.geometry import wrap_angle

from .maps import ParticleMaps

NULL_LIKELIHOOD = -0.5
QUAD_VALUES_MAX = 64 << 20   # bytes of the score's corner table beyond which the levels are looked up
_MOVES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


@dataclass
class Fields:
    """Distance levels (N, h, w) uint8 on a window of every particle's map, plus lookup tables.

    ``level[i, r, c]`` indexes ``distances2``: the squared distance [m²] from the centre of cell
    (r, c) to the nearest occupied cell centre of particle i's map within the kernel; the last
    level means "none". ``score_lut``/``loglik_lut`` turn levels into per-beam values; window
    cell (0, 0) has its lower-left corner at (x0, y0).
    """

    level: np.ndarray
    score_lut: np.ndarray
    loglik_lut: np.ndarray
    x0: float
    y0: float
    resolution: float
    _quads: Optional[np.ndarray] = field(default=None, init=False, repr=False, compare=False)
    _score_quads: Optional[np.ndarray] = field(default=None, init=False, repr=False, compare=False)

    @property
    def null_loglik(self) -> float:
        return float(self.loglik_lut[-1])

    def subset(self, index: np.ndarray) -> "Fields":
        return Fields(self.level[index], self.score_lut, self.loglik_lut, self.x0, self.y0, self.resolution)

    @property
    def quads(self) -> np.ndarray:
        """(N, h, w) uint32: the levels of cells (r, c), (r, c+1), (r+1, c), (r+1, c+1) as 4 bytes.

        One gather then fetches the four corners of a bilinear lookup (built once per field,
        4 bytes per cell; the last row and column are never read).
        """
        if self._quads is None:
            lev = self.level
            q = np.empty(lev.shape + (4,), dtype=np.uint8)
            q[..., 0] = lev
            q[:, :, :-1, 1] = lev[:, :, 1:]
            q[:, :-1, :, 2] = lev[:, 1:, :]
            q[:, :-1, :-1, 3] = lev[:, 1:, 1:]
            q[:, :, -1, 1] = q[:, -1, :, 2] = q[:, -1, :, 3] = q[:, :, -1, 3] = 0
            self._quads = q.view(np.uint32)[..., 0]
        return self._quads

    def _value_quads(self, lut: np.ndarray) -> Optional[np.ndarray]:
        """(N·h·w,) complex128: the four corners' score_lut values as float32 bytes, for the climb's
        many lookups (16 bytes per cell; None for other tables or windows over QUAD_VALUES_MAX)."""
        if lut is not self.score_lut or self.level.size * 16 > QUAD_VALUES_MAX:
            return None
        if self._score_quads is None:
            values = lut[self.quads.view(np.uint8).reshape(self.level.shape + (4,))]
            self._score_quads = values.view(np.complex128).reshape(-1)
        return self._score_quads

    def _bilinear(self, lut: np.ndarray, x: np.ndarray, y: np.ndarray,
                  particles: Optional[np.ndarray] = None) -> np.ndarray:
        """lut[level] bilinearly interpolated at world points x, y of shape (n, ...).

        Row i of x, y is looked up in particle ``particles[i]``'s field (default: particle i;
        a one-particle field serves every row).
        """
        # in place, operation for operation as (x - x0) / res - 0.5 etc.: fewer temporaries, same bits
        n_fields, h, w = self.level.shape
        u = np.subtract(x, self.x0)
        u /= self.resolution
        u -= 0.5
        v = np.subtract(y, self.y0)
        v /= self.resolution
        v -= 0.5
        c0 = np.floor(u)
        r0 = np.floor(v)
        u -= c0
        v -= r0
        fu = u.astype(np.float32)
        fv = v.astype(np.float32)
        c0 = c0.astype(np.int64)
        r0 = r0.astype(np.int64)
        # 0 <= c0 < w - 1 and 0 <= r0 < h - 1 in one comparison each (negatives wrap round)
        inside = c0.view(np.uint64) < w - 1
        inside &= r0.view(np.uint64) < h - 1
        # default: row i in field i, or every row in the one field of a single-particle window
        part = np.arange(n_fields) if particles is None else np.asarray(particles)
        base = r0
        base += (part * h).reshape((part.shape[0],) + (1,) * (x.ndim - 1))
        base *= w
        base += c0
        base *= inside
        table = self._value_quads(lut)
        if table is None:
            corners = lut[self.quads.reshape(-1)[base].view(np.uint8).reshape(base.shape + (4,))]
        else:
            corners = np.take(table, base).view(np.float32).reshape(base.shape + (4,))
        f00, f01, f10, f11 = corners[..., 0], corners[..., 1], corners[..., 2], corners[..., 3]
        top = np.subtract(f01, f00)
        top *= fu
        top += f00
        value = np.subtract(f11, f10)
        value *= fu
        value += f10                 # bottom
        value -= top
        value *= fv
        value += top
        np.logical_not(inside, out=inside)
        value[inside] = lut[-1]
        return value

    def score_at(self, x, y, particles: Optional[np.ndarray] = None) -> np.ndarray:
        return self._bilinear(self.score_lut, x, y, particles)

    def loglik_at(self, x, y, particles: Optional[np.ndarray] = None) -> np.ndarray:
        return self._bilinear(self.loglik_lut, x, y, particles)


def _kernel_groups(k: int):
    """Offsets (dr, dc) of a round kernel of radius k cells, grouped by squared distance."""
    groups = {}
    for dr in range(-k, k + 1):
        for dc in range(-k, k + 1):
            d2 = dr * dr + dc * dc
            if d2 <= (k + 0.5) ** 2:
                groups.setdefault(d2, []).append((dr, dc))
    return groups


def _levels(occ: np.ndarray, k: int):
    """(levels uint8 (N, h, w), squared distances in cells) of the nearest occupied cell within k."""
    n, h, w = occ.shape
    groups = _kernel_groups(k)
    dist2 = sorted(groups)
    level = np.full((n, h, w), len(dist2), dtype=np.uint8)
    unset = np.ones((n, h, w), dtype=bool)
    for lev, d2 in enumerate(dist2):
        near = np.zeros((n, h, w), dtype=bool)
        for dr, dc in groups[d2]:
            # window cell (r, c) looks at occ[r + dr, c + dc]
            src = occ[:, max(dr, 0):h + min(dr, 0), max(dc, 0):w + min(dc, 0)]
            dst = near[:, max(-dr, 0):h + min(-dr, 0), max(-dc, 0):w + min(-dc, 0)]
            np.logical_or(dst, src, out=dst)
        near &= unset
        level[near] = lev
        unset &= ~near
    return level, np.array(dist2, dtype=np.float64)


def build_fields(maps: ParticleMaps, occ_thresh: float, kernel_size: int, sigma: float, lsigma: float,
                 bounds) -> Fields:
    """Fields of every particle's map on the window ``bounds`` = (xmin, ymin, xmax, ymax) [m].

    Cost: one boolean OR per kernel offset over the (N, h, w) window.
    """
    info = maps.info
    res = info.resolution
    (c_lo, c_hi), (r_lo, r_hi) = info.world_to_cell([bounds[0], bounds[2]], [bounds[1], bounds[3]])
    c_lo, r_lo = max(int(c_lo), 0), max(int(r_lo), 0)
    c_hi, r_hi = min(int(c_hi) + 1, info.width), min(int(r_hi) + 1, info.height)
    if c_hi - c_lo < 2 or r_hi - r_lo < 2:
        c_lo, r_lo, c_hi, r_hi = 0, 0, info.width, info.height
    occ = maps.occupied(occ_thresh, slice(r_lo, r_hi), slice(c_lo, c_hi))
    if occ.shape[1] < 2 or occ.shape[2] < 2:
        occ = np.zeros((occ.shape[0], 2, 2), dtype=bool)
    level, d2 = _levels(occ, kernel_size)
    d2m = d2 * res * res
    score_lut = np.append(np.exp(-d2m / sigma), 0.0).astype(np.float32)
    loglik_lut = np.append(-d2m / lsigma, NULL_LIKELIHOOD / lsigma).astype(np.float32)
    return Fields(level, score_lut, loglik_lut, info.origin_x + c_lo * res, info.origin_y + r_lo * res, res)


def _transform(poses: np.ndarray, points: np.ndarray):
    """World x, y of base-frame points (B, 2) for poses (..., 3): arrays (..., B)."""
    c = np.cos(poses[..., 2:3])
    s = np.sin(poses[..., 2:3])
    # in place, as x0 + c·px - s·py and y0 + s·px + c·py (the same rounding)
    x = np.multiply(c, points[:, 0])
    x += poses[..., 0:1]
    t = np.multiply(s, points[:, 1])
    x -= t
    y = np.multiply(s, points[:, 0])
    y += poses[..., 1:2]
    np.multiply(c, points[:, 1], out=t)
    y += t
    return x, y


def score(fields: Fields, poses: np.ndarray, points: np.ndarray,
          particles: Optional[np.ndarray] = None) -> np.ndarray:
    """Sum of per-beam scores; poses (N, 3) -> (N,) or (N, K, 3) -> (N, K).

    Row i of ``poses`` is scored in the field of particle ``particles[i]`` (default: i).
    """
    x, y = _transform(poses, points)
    return fields.score_at(x, y, particles).sum(axis=-1, dtype=np.float64)


def log_likelihood(fields: Fields, poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Sum of per-beam log-likelihoods for poses (N, 3) -> (N,)."""
    x, y = _transform(poses, points)
    return fields.loglik_at(x, y).sum(axis=-1, dtype=np.float64)


def _prior_cost(cand: np.ndarray, start: np.ndarray, prior) -> np.ndarray:
    """0.5·weight·(|Δxy|²/σ_xy² + Δyaw²/σ_yaw²) of candidate poses against their start poses."""
    weight, sigma_xy, sigma_yaw = prior
    d = cand - start
    dyaw = wrap_angle(d[..., 2])
    return 0.5 * weight * ((d[..., 0] ** 2 + d[..., 1] ** 2) / sigma_xy ** 2 + dyaw ** 2 / sigma_yaw ** 2)


def hill_climb(fields: Fields, poses: np.ndarray, points: np.ndarray, lstep: float, astep: float,
               iterations: int, max_steps: int = 200, prior=None):
    """gmapping's ScanMatcher::optimize for all particles; returns (poses (N, 3), scores (N,)).

    ``prior`` = (weight, sigma_xy [m], sigma_yaw [rad][, centres (N, 3)]) (an extension; None =
    upstream): the climb maximises score − 0.5·weight·(|Δxy|²/σ_xy² + Δyaw²/σ_yaw²), Δ = the
    offset from the centre (default: the start pose), so it no longer slides along a wall or a
    corridor for a fraction of a beam. The returned scores are the plain scores at the poses.
    """
    poses = np.array(poses, dtype=float)
    start = poses.copy()
    if prior is not None and len(prior) > 3:
        start = np.asarray(prior[3], dtype=float)
        prior = prior[:3]
    n = len(poses)
    current = score(fields, poses, points)
    if prior is not None:
        current = current - _prior_cost(poses, start, prior)
    best = np.full(n, -np.inf)
    ldelta = np.full(n, float(lstep))
    adelta = np.full(n, float(astep))
    refinement = np.zeros(n, dtype=int)
    active = np.ones(n, dtype=bool)
    for _ in range(max_steps):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        refine = best[idx] >= current[idx]
        refinement[idx] += refine
        ldelta[idx] = np.where(refine, ldelta[idx] * 0.5, ldelta[idx])
        adelta[idx] = np.where(refine, adelta[idx] * 0.5, adelta[idx])
        best[idx] = current[idx]
        step = np.stack([ldelta[idx], ldelta[idx], adelta[idx]], axis=1)       # (n, 3)
        cand = poses[idx, None, :] + _MOVES[None, :, :] * step[:, None, :]     # (n, 6, 3)
        s = score(fields, cand, points, idx if idx.size < n else None)
        if prior is not None:
            s = s - _prior_cost(cand, start[idx, None, :], prior)
        k = np.argmax(s, axis=1)
        s_best = s[np.arange(idx.size), k]
        better = s_best > current[idx]
        moved = idx[better]
        poses[moved] = cand[better, k[better]]
        current[moved] = s_best[better]
        active[idx] = (current[idx] > best[idx]) | (refinement[idx] < iterations)
    poses[:, 2] = wrap_angle(poses[:, 2])
    if prior is not None:
        current = score(fields, poses, points)
    return poses, current


def scan_window(poses: np.ndarray, points: np.ndarray, margin: float):
    """(xmin, ymin, xmax, ymax) covering the end points of every pose plus ``margin`` [m]."""
    x, y = _transform(np.asarray(poses, float), points)
    return (float(x.min()) - margin, float(y.min()) - margin, float(x.max()) + margin,
            float(y.max()) + margin)


def climb(maps: ParticleMaps, poses: np.ndarray, points: np.ndarray, occ_thresh: float, kernel_size: int,
          sigma: float, lsigma: float, lstep: float, astep: float, iterations: int, margin: float = 1.0,
          prior=None):
    """Scan-match every particle against its own map (``prior``: see :func:`hill_climb`).

    Returns (fields, or None without points; matched poses (N, 3); scores (N,)).
    """
    poses = np.asarray(poses, dtype=float)
    if len(points) == 0:
        return None, poses.copy(), np.zeros(len(poses))
    fields = build_fields(maps, occ_thresh, kernel_size, sigma, lsigma, scan_window(poses, points, margin))
    matched, scores = hill_climb(fields, poses, points, lstep, astep, iterations, prior=prior)
    return fields, matched, scores


def match(maps: ParticleMaps, poses: np.ndarray, points: np.ndarray, occ_thresh: float, kernel_size: int,
          sigma: float, lsigma: float, lstep: float, astep: float, iterations: int, margin: float = 1.0,
          prior=None):
    """:func:`climb`, returning (matched poses (N, 3), scores (N,), log-likelihoods there (N,))."""
    fields, matched, scores = climb(maps, poses, points, occ_thresh, kernel_size, sigma, lsigma, lstep, astep,
                                    iterations, margin, prior)
    if fields is None:
        return matched, scores, np.zeros(len(matched))
    return matched, scores, log_likelihood(fields, matched, points)
