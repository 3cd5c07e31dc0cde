"""Legs: how far the robot may drive along a heading, and which leg the last turn saw free tells
the candidates apart best. No ROS.

A leg must be safe three ways (:func:`safe_length`): its corridor (``half_width``) clear of
every reading since the latest turn began up to a distance kept short of the nearest
(:func:`free_leg_lengths`; -Inf readings, something too near, count at 0.3 m), its centre line
on space those scans saw through (:func:`seen_through`; NaN saw nothing), and free in the map
under every plausible hypothesis (:func:`map_free_lengths`). Before and while driving, the
live view ahead must confirm it (:func:`ahead_clear`: a view that reads almost only NaN / -Inf
counts as something too near). Where no route tells the hypotheses apart, :func:`choose_leg`
picks the leg the last turn saw free where the candidates' predicted views differ most
(:func:`view_difference`).

Scans here are the localiser's rows ``(t, odom pose of the beams' origin, headings, ranges)``;
headings of legs are in the robot frame of the odom pose ``odom`` (the latest); hypotheses are
those of :func:`.route_planning.hypotheses`; ``config`` is an
:class:`.auto_localizer.AutoLocalizerConfig`.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
from scipy.ndimage import binary_dilation

from diffbot_base.geometry import compose, inverse, relative, wrap_angle

from ..grid import GridInfo, trace_rays
from .candidates import Candidate
from .localizer_map import LocalizerMap
from .scan_stitching import seen_reach, stitch_scans

__all__ = ["ahead_clear", "choose_leg", "free_leg_lengths", "map_free_lengths", "obstacle_points",
           "plausible", "safe_length", "seen_headings", "seen_through", "too_near_points", "view_difference"]


def free_leg_lengths(points: np.ndarray, headings: np.ndarray, seen: np.ndarray, half_width: float,
                     max_length: float) -> np.ndarray:
    """For each heading [rad] (robot frame), how far the robot can drive straight before its
    corridor of ``half_width`` meets a reading (``points`` (N, 2) in the robot frame), capped at
    ``max_length``; 0 where ``seen`` is false (the turn did not see that way: never drive blind)."""
    out = np.zeros(len(headings))
    for i, h in enumerate(headings):
        if not seen[i]:
            continue
        c, s = math.cos(h), math.sin(h)
        along = points[:, 0] * c + points[:, 1] * s
        across = -points[:, 0] * s + points[:, 1] * c
        blocking = (along > 0.0) & (np.abs(across) <= half_width)
        out[i] = min(max_length, float(along[blocking].min())) if blocking.any() else max_length
    return out


def too_near_points(scans, odom) -> np.ndarray:
    """-Inf readings of ``scans`` (something within range_min) as points at 0.3 m, in the frame
    of the odometry pose ``odom``."""
    near = [(p, h[r == -np.inf], np.full(int((r == -np.inf).sum()), 0.3)) for _, p, h, r in scans]
    return stitch_scans(near, odom, voxel=None)


def obstacle_points(scans, odom, config) -> np.ndarray:
    """What a leg must keep clear of, (N, 2) in the frame of ``odom``: the endpoints of ``scans``
    (thinned to ``voxel``, within ``max_range``) and their -Inf readings at 0.3 m."""
    pts = stitch_scans([(p, h, r) for _, p, h, r in scans], odom, voxel=config.voxel, max_range=config.max_range)
    near = too_near_points(scans, odom)
    return np.vstack([pts, near]) if len(near) else pts


def map_free_lengths(hyps, headings: np.ndarray, max_length: float, lmap: LocalizerMap, config) -> np.ndarray:
    """Per heading: how far the map leaves the robot's corridor free, the shortest over the
    plausible hypotheses ``hyps``: what the camera cannot see (too near, too dark) the map may
    still know, and under every place the robot may be at the leg must be free."""
    cfg = config
    out = np.full(len(headings), max_length)
    if not hyps:
        return out
    steps = np.arange(0.0, max_length + 1e-9, 0.5 * lmap.info.resolution)
    for (x, y, yaw), _ in hyps:
        a = yaw + headings[:, None]
        room, inside = lmap.clearance_at(x + steps[None, :] * np.cos(a), y + steps[None, :] * np.sin(a))
        ok = inside & (room > lmap.need(x, y, cfg.half_width, steps, cfg.plan_clearance)[None, :])
        first_bad = np.where(ok.all(axis=1), len(steps), np.argmin(ok, axis=1))
        out = np.minimum(out, np.where(first_bad >= len(steps), max_length, steps[np.maximum(first_bad - 1, 0)]))
    return out


def seen_through(scans, odom, heading: float, length: float, config) -> float:
    """How far along ``heading`` (robot frame) ``scans`` saw through the centre line: a ray passed
    (up to 0.1 m short of its reading) through each 0.1 m cell on it or a neighbour; the first
    0.15 m are the robot's own place."""
    cfg = config
    res, half = 0.1, cfg.max_range + 0.5
    info = GridInfo(res, int(2 * half / res), int(2 * half / res), -half, -half)
    seen = np.zeros(info.shape, dtype=bool)
    inv = inverse(odom)
    for _, pose, h, r in scans[::2]:
        ox, oy, oyaw = compose(inv, pose)
        reach = seen_reach(r, cfg.max_range) - 0.1
        sel = reach > 0.1
        if not sel.any():
            continue
        a = oyaw + h[sel][::2]
        d = reach[sel][::2]
        col, row, _ = trace_rays(info, ox, oy, ox + d * np.cos(a), oy + d * np.sin(a))
        seen[row, col] = True
    seen = binary_dilation(seen, np.ones((3, 3), dtype=bool))    # a ray passed within a cell
    steps = np.arange(0.0, length + 1e-9, 0.05)
    col, row = info.world_to_cell(steps * math.cos(heading), steps * math.sin(heading))
    inside = info.in_bounds(col, row)
    ok = np.zeros(len(steps), dtype=bool)
    ok[inside] = seen[row[inside], col[inside]]
    ok[steps <= 0.15] = True                            # where the robot's body is now
    if ok.all():
        return length
    return float(steps[max(int(np.argmin(ok)) - 1, 0)])


def safe_length(scans, odom, hyps, heading: float, length: float, front: float, lmap: LocalizerMap,
                config) -> float:
    """How far [m] (up to ``length``) a leg at ``heading`` (robot frame) may go: its corridor
    (``half_width``) clear of every reading of ``scans`` (those since the latest turn began;
    -Inf ones at 0.3 m) up to ``front`` short of the nearest, its centre line on space those
    scans saw through (a ray passed it before its reading; NaN saw nothing), and free in the map
    under every plausible hypothesis."""
    cfg = config
    if not scans:
        return 0.0
    blocking = obstacle_points(scans, odom, cfg)
    hs = np.array([heading])
    free = free_leg_lengths(blocking, hs, np.array([True]), cfg.half_width, length + front)
    free = np.minimum(free, map_free_lengths(hyps, hs, length + front, lmap, cfg))
    out = min(length, float(free[0]) - front)
    return max(0.0, min(out, seen_through(scans, odom, heading, length, cfg)))


def ahead_clear(latest, mount, length: float, front: float, config) -> float:
    """How far [m] the latest scan ``latest`` (base-frame headings, ranges; beams from ``mount``
    (x, y) in the base frame) shows the robot's corridor (``half_width``) free straight ahead,
    keeping ``front`` to a reading, capped at ``length``; 0 when the middle of the view reads
    mostly NaN or -Inf (too near to measure: never drive into what is not seen)."""
    cfg = config
    if latest is None:
        return 0.0
    h, r = latest
    middle = np.abs(h) <= math.radians(15.0)
    if not middle.any():
        return 0.0                              # the sensor does not look ahead
    # NaN is "no reading": too near (< range_min) or too far for the camera; a view ahead that
    # reads almost nothing is taken as something too near to measure
    unseen = np.isnan(r[middle]) | (r[middle] == -np.inf)
    if unseen.mean() > 0.9:
        return 0.0
    ok = np.isfinite(r)
    along = mount[0] + r[ok] * np.cos(h[ok])
    across = mount[1] + r[ok] * np.sin(h[ok])
    ahead = (along > 0.0) & (np.abs(across) <= cfg.half_width)
    free = float(along[ahead].min()) - front if ahead.any() else cfg.max_range - front
    return max(0.0, min(length, free))


def seen_headings(scans, odom, headings: np.ndarray) -> np.ndarray:
    """True for the headings (robot frame) ``scans`` (the last turn's) had a reading (finite or
    +Inf) near."""
    x, y, yaw = odom
    hit = np.zeros(len(headings), dtype=bool)
    tol = math.pi / len(headings)
    for _, (px, py, pyaw), h, r in scans:
        valid = ~np.isnan(r) & (r != -np.inf)
        if not valid.any():
            continue
        dirs = wrap_angle(pyaw + h[valid] - yaw)
        diff = np.abs(wrap_angle(headings[:, None] - dirs[None, :]))
        hit |= (diff <= tol).any(axis=1)
    return hit


def plausible(candidates: Sequence[Candidate], share: float) -> List[Candidate]:
    """The top four candidates scoring at least ``share`` x the best."""
    if not candidates:
        return []
    best = candidates[0].score
    return [c for c in candidates[:4] if c.score >= share * best]


def view_difference(cands: Sequence[Candidate], reference, odom, headings: np.ndarray, length: np.ndarray,
                    lmap: LocalizerMap, config) -> np.ndarray:
    """Per leg heading: the score-weighted mean difference of the candidates' (poses of the robot
    at odom pose ``reference``) predicted 360 deg views [m] at the leg's end (0 with fewer than
    two candidates)."""
    cfg = config
    if len(cands) < 2:
        return np.zeros(len(headings))
    rel = relative(reference, odom)        # robot now, in the reference frame
    beams = np.linspace(-math.pi, math.pi, cfg.view_beams, endpoint=False)
    views = []
    for c in cands:
        now = compose((c.x, c.y, c.yaw), rel)
        ends = np.column_stack([now[0] + length * np.cos(now[2] + headings),
                                now[1] + length * np.sin(now[2] + headings), now[2] + headings])
        views.append(lmap.raycast(ends[:, :1], ends[:, 1:2], ends[:, 2:3] + beams[None, :], cfg.max_range))
    out = np.zeros(len(headings))
    total = 0.0
    for i in range(len(cands)):
        for j in range(i + 1, len(cands)):
            w = cands[i].score * cands[j].score
            out += w * np.abs(views[i] - views[j]).mean(axis=1)
            total += w
    return out / max(total, 1e-9)


def choose_leg(turn_scans, odom, candidates: Sequence[Candidate], reference, hyps, lmap: LocalizerMap,
               config) -> Optional[Tuple[float, float, float]]:
    """(heading in the odom frame, length, utility) of the most telling leg the last turn
    (``turn_scans``) saw free, or None when no heading leaves ``min_leg``."""
    cfg = config
    x, y, yaw = odom
    headings = (np.arange(cfg.heading_bins) + 0.5) * 2.0 * math.pi / cfg.heading_bins - math.pi
    seen = seen_headings(turn_scans, odom, headings)
    blocking = obstacle_points(turn_scans, odom, cfg)
    free = free_leg_lengths(blocking, headings, seen, cfg.half_width, cfg.leg + cfg.min_front)
    free = np.minimum(free, map_free_lengths(hyps, headings, cfg.leg + cfg.min_front, lmap, cfg))
    length = np.minimum(cfg.leg, free - cfg.min_front)
    ok = length >= cfg.min_leg
    if not ok.any():
        return None
    utility = view_difference(plausible(candidates, cfg.plausible), reference, odom, headings, length, lmap,
                              cfg) + 0.1 * length
    utility[~ok] = -np.inf
    i = int(np.argmax(utility))
    return float(wrap_angle(yaw + headings[i])), float(length[i]), float(utility[i])
