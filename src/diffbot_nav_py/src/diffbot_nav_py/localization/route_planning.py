"""Routes towards a place that tells the candidates apart. No ROS.

The plausible hypotheses (:func:`hypotheses`: candidates scoring at least ``plausible`` of the
best, at most ``plan_hypotheses``, none that puts the robot within ``plan_clearance`` of a wall)
all agree on how the robot moves relative to where it is now, so :func:`plan_route` works on a
grid in the robot's frame: a cell is open when it is ``half_width + plan_margin`` clear of the
map's walls under *every* hypothesis. Over the cells reachable through open cells (Dijkstra,
within ``plan_range``) it predicts each hypothesis's 360 deg view (ray casts on the map,
precomputed once per map on a ``view_lattice`` grid, :meth:`.localizer_map.LocalizerMap.views`)
and counts for each pair the readings whose ranges differ clearly (:func:`view_worth`); the goal
is the nearest place (geodesic) where the worst pair differs (nearly) the most, and the route is
that path cut into straight segments on open cells. :func:`blind_ahead` tells where the camera
would look beyond its far limit (``blind_range``) along a leg.

Hypotheses are ``((x, y, yaw) of the robot now in the map, score)``; ``config`` is an
:class:`.auto_localizer.AutoLocalizerConfig`.
"""
from __future__ import annotations

import math
from typing import List, Sequence, Tuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from diffbot_base.geometry import compose, relative

from .candidates import Candidate
from .localizer_map import LocalizerMap

__all__ = ["blind_ahead", "hypotheses", "plan_route", "route_length", "view_worth"]

Hypothesis = Tuple[Tuple[float, float, float], float]


def hypotheses(candidates: Sequence[Candidate], reference, odom, lmap: LocalizerMap, config) -> List[Hypothesis]:
    """The plausible candidates as (the robot's pose now in the map, score): the candidates
    scoring at least ``plausible`` x the best, at most ``plan_hypotheses`` of them, leaving
    out those that put the robot now within ``plan_clearance`` of a wall (its body would
    touch it: a fit that slid into a corner; if kept, it would forbid every leg). The
    candidates are poses of the robot at odom pose ``reference``; it is at ``odom`` now."""
    if not candidates or reference is None:
        return []
    cfg = config
    rel = relative(reference, odom)
    best = candidates[0].score
    clearance = lmap.clearance()
    out = []
    for c in candidates[:cfg.plan_hypotheses]:
        if c.score < cfg.plausible * best:
            continue
        now = tuple(float(v) for v in compose((c.x, c.y, c.yaw), rel))
        col, row = lmap.info.world_to_cell(now[0], now[1])
        if not (lmap.info.in_bounds(col, row) and clearance[row, col] >= cfg.plan_clearance):
            continue                # the robot's body would touch a wall there: not steering
        out.append((now, c.score))
    return out


def plan_route(hyps: Sequence[Hypothesis], odom, lmap: LocalizerMap, config):
    """Where to look from, and how to get there: ``(waypoints in odom, readings)`` or None.

    The robot's motion relative to where it is now (odom pose ``odom``) is the same under every
    plausible hypothesis, so the planner works on a grid in the robot's frame: a cell is open
    when, under *every* hypothesis, it lies ``half_width + plan_margin`` clear of the map's walls
    (unknown counts as wall; near the robot less, :meth:`.localizer_map.LocalizerMap.need`). Over
    the cells reachable from the robot through open cells (Dijkstra, 8-connected, within
    ``plan_range``) it predicts each hypothesis's 360 deg view and counts, for each pair of
    hypotheses, the readings [voxels] whose predicted ranges differ by more than
    ``view_tolerance``; a cell's worth is the smallest count over the pairs, capped at
    ``view_readings`` (a clear difference, :func:`view_worth`). The goal is the nearest cell
    (geodesic) worth at least 90 % of the best cell; None with fewer than two hypotheses or when
    the best cell is worth under ``min_view_readings`` (nothing within reach tells them apart: a
    symmetric room). The path is shortened to straight segments that stay on open cells."""
    cfg = config
    if len(hyps) < 2:
        return None
    res = cfg.plan_resolution
    n = int(math.ceil(cfg.plan_range / res))
    side = 2 * n + 1
    ax = (np.arange(side) - n) * res
    px, py = np.meshgrid(ax, ax)                       # robot frame, row = y index, col = x index
    open_ = np.ones(px.shape, dtype=bool)
    dist0 = np.hypot(px, py)
    for (hx, hy, hyaw), _ in hyps:
        c, s_ = math.cos(hyaw), math.sin(hyaw)
        room, inside = lmap.clearance_at(hx + c * px - s_ * py, hy + s_ * px + c * py)
        need = lmap.need(hx, hy, cfg.half_width + cfg.plan_margin, dist0, cfg.plan_clearance)
        open_ &= inside & (room >= need)
    src = n * side + n
    open_.flat[src] = True                              # the robot is where it is
    dist, pred = _geodesic(open_, src, res, cfg.plan_range)
    reach = np.isfinite(dist)
    # candidate goals: every other reachable cell (0.2 m apart), and the robot's own
    sub = np.zeros(px.shape, dtype=bool)
    sub[::2, ::2] = True
    goals = np.flatnonzero(reach & sub.ravel())
    if src not in goals:
        goals = np.append(goals, src)
    worth = view_worth(hyps, px.ravel()[goals], py.ravel()[goals], lmap, cfg)
    top = float(worth.max())
    if top < cfg.min_view_readings:
        return None
    good = goals[worth >= 0.9 * top]
    goal = int(good[np.argmin(dist.ravel()[good])])
    cells = [goal]
    while cells[-1] != src and pred[cells[-1]] >= 0:
        cells.append(int(pred[cells[-1]]))
    cells = cells[::-1]
    pts = np.column_stack([px.ravel()[cells], py.ravel()[cells]])
    way = _shortcut(pts, open_, n, res)
    odom_way = compose(odom, np.column_stack([way, np.zeros(len(way))]))
    return [(float(a), float(b)) for a, b in np.atleast_2d(odom_way)[:, :2]], top


def _geodesic(open_: np.ndarray, src: int, res: float, limit: float):
    """Dijkstra over the open cells of a square grid (8-connected): distances [m] (inf where
    unreachable) and predecessors (flat indices, -9999 at the source / unreachable)."""
    h, w = open_.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, wts = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ra, rb = slice(0, h - dr), slice(dr, h)
        ca, cb = (slice(0, w - dc), slice(dc, w)) if dc >= 0 else (slice(-dc, w), slice(0, w + dc))
        both = open_[ra, ca] & open_[rb, cb]
        rows.append(idx[ra, ca][both])
        cols.append(idx[rb, cb][both])
        wts.append(np.full(int(both.sum()), res * math.hypot(dr, dc)))
    graph = coo_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(h * w, h * w)).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=src, return_predecessors=True, limit=limit)
    return dist, pred


def _shortcut(pts: np.ndarray, open_: np.ndarray, n: int, res: float) -> np.ndarray:
    """The path's cells (robot frame, from the robot) as straight segments between the
    waypoints kept, each segment on open cells only (sampled every res / 2)."""
    def clear(a, b):
        k = max(2, int(math.ceil(np.hypot(*(b - a)) / (0.5 * res))) + 1)
        t = np.linspace(0.0, 1.0, k)[:, None]
        q = a[None, :] + t * (b - a)[None, :]
        col = np.rint(q[:, 0] / res).astype(int) + n
        row = np.rint(q[:, 1] / res).astype(int) + n
        return bool(open_[row, col].all())
    out, i = [], 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not clear(pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out) if out else pts[-1:].copy()


def view_worth(hyps: Sequence[Hypothesis], gx: np.ndarray, gy: np.ndarray, lmap: LocalizerMap,
               config) -> np.ndarray:
    """Per robot-frame goal (gx, gy): the smallest, over the pairs of hypotheses, number of
    predicted readings (voxels) that differ between their 360 deg views there, capped at
    ``view_readings``; 0 where a view is unknown (the goal off the map's view lattice)."""
    cfg = config
    lattice, views, step = lmap.views(cfg.view_lattice, cfg.view_beams, cfg.max_range)
    info = lmap.info
    beams = views.shape[1]
    j = np.arange(beams)
    pv = []
    for (hx, hy, hyaw), _ in hyps:
        c, s_ = math.cos(hyaw), math.sin(hyaw)
        wx, wy = hx + c * gx - s_ * gy, hy + s_ * gx + c * gy
        lc = np.floor((wx - info.origin_x) / step).astype(int)
        lr = np.floor((wy - info.origin_y) / step).astype(int)
        ok = (lc >= 0) & (lc < lattice.shape[1]) & (lr >= 0) & (lr < lattice.shape[0])
        k = np.full(len(gx), -1)
        k[ok] = lattice[lr[ok], lc[ok]]
        shift = int(round(hyaw / (2.0 * math.pi / beams)))
        v = views[np.maximum(k, 0)][:, (j + shift) % beams]      # robot-frame beam j
        v[k < 0] = np.nan
        pv.append(v)
    per_beam = (2.0 * math.pi / beams) / cfg.voxel
    worth = np.full(len(gx), np.inf)
    for a in range(len(pv)):
        for b in range(a + 1, len(pv)):
            near = np.fmin(pv[a], pv[b])
            far = np.fmax(pv[a], pv[b])
            # a beam differs only if it differs from the other view's beam and both its
            # neighbours, both ways: the lattice (a cell off) and the beam rounding (half a
            # beam) alone then cannot make two mirror-image views differ at grazing walls
            gap = np.full(near.shape, np.inf)
            for sh in (-1, 0, 1):
                gap = np.fmin(gap, np.abs(pv[a] - np.roll(pv[b], sh, axis=1)))
                gap = np.fmin(gap, np.abs(np.roll(pv[a], sh, axis=1) - pv[b]))
            differ = (gap > cfg.view_tolerance) & (near <= cfg.max_range - 0.5) & (far >= 0.45)
            readings = (differ * np.maximum(near, 0.45) * per_beam).sum(axis=1)
            readings[np.isnan(pv[a]).any(axis=1) | np.isnan(pv[b]).any(axis=1)] = 0.0
            worth = np.minimum(worth, readings)
    return np.minimum(worth, cfg.view_readings)


def blind_ahead(hyps: Sequence[Hypothesis], heading: float, lmap: LocalizerMap, config) -> bool:
    """True when, under some plausible hypothesis, the map predicts that the middle of the
    camera's view along ``heading`` (robot frame) lies beyond the camera's far limit
    (``blind_range``): the live check ahead would read NaN there and stop the leg."""
    cfg = config
    beams = np.radians(np.linspace(-15.0, 15.0, 7))
    for (hx, hy, hyaw), _ in hyps:
        r = lmap.raycast(hx, hy, hyaw + heading + beams, cfg.blind_range + 0.1)
        if np.mean(r > cfg.blind_range) > 0.85:
            return True
    return False


def route_length(odom, route) -> float:
    """[m] from the odom pose ``odom`` along the waypoints ``route``."""
    pts = np.vstack([odom[:2], np.asarray(route)])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())
