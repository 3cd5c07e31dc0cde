"""The decision: accept a place only when it is clearly ahead of the best other one; the candidates
re-ranked first with what the rays saw through. No ROS.

A look-alike place can fit a turn's scans as well as the true one (two identical rooms, a
symmetric hall, a long corridor), so :func:`decide` never accepts on the best place's fit alone:
it needs the runner-up below ``accept_ratio`` of the best and at least ``min_margin`` readings
fewer explained. :func:`rescore` drops the candidates that would put the robot's body in a wall
and subtracts from each score the share of the rays' free-space samples
(:func:`.scan_stitching.free_samples`) that land inside a wall there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import List, Sequence

import numpy as np

from diffbot_base.geometry import compose

from .candidates import Candidate
from .localizer_map import LocalizerMap
from .scan_stitching import free_samples

__all__ = ["Decision", "decide", "rescore"]


@dataclass(frozen=True)
class Decision:
    """What :func:`decide` made of a ranked candidate list."""

    accept: bool
    reason: str
    ratio: float                      # runner-up score / best score (0 without a runner-up)
    margin: float                     # (best - runner-up score) x points: readings more explained


def decide(candidates: Sequence[Candidate], points: int, accept_ratio: float, min_margin: float,
           min_score: float, unseen_bound: float = 0.0) -> Decision:
    """Accept the best candidate only if it scores at least ``min_score`` and the best *other*
    place scores below ``accept_ratio`` times it and at least ``min_margin`` readings' worth
    (score difference x ``points``) less. Scores are mean likelihoods per reading, so the margin
    counts how many more readings the best place explains: the evidence that tells two places
    apart, which a ratio alone hides when most readings fit both (a symmetric hall).

    ``unseen_bound``: a score that places the search did not decide may still reach (a search
    stopped by its work budget is exact only down to its last threshold); the runner-up counts
    as at least that good."""
    if not candidates:
        return Decision(False, "no place in the map fits the scans", 1.0, 0.0)
    best = candidates[0]
    listed = candidates[1].score if len(candidates) > 1 else 0.0
    second = max(listed, float(unseen_bound))
    ratio = second / best.score if best.score > 0 else 1.0
    margin = (best.score - second) * points
    if best.score < min_score:
        return Decision(False, f"the best place fits the scans too poorly (score {best.score:.2f} < "
                               f"{min_score:.2f})", ratio, margin)
    if ratio > accept_ratio or margin < min_margin:
        if len(candidates) > 1 and listed >= second:
            other = candidates[1]
            runner_up = (f"({other.x:.2f}, {other.y:.2f}, {math.degrees(other.yaw):.0f} deg) "
                         f"{other.score:.3f}")
        else:
            runner_up = f"a place the search did not finish with may reach {second:.3f}"
        return Decision(False, f"a look-alike place fits nearly as well: ({best.x:.2f}, {best.y:.2f}, "
                               f"{math.degrees(best.yaw):.0f} deg) scores {best.score:.3f}, {runner_up} "
                               f"(ratio {ratio:.3f}, margin {margin:.0f} of {points} readings; "
                               f"needed <= {accept_ratio:.2f} and >= {min_margin:.0f})", ratio, margin)
    return Decision(True, f"({best.x:.2f}, {best.y:.2f}, {math.degrees(best.yaw):.0f} deg) scores "
                          f"{best.score:.3f}, the next place {ratio:.2f} of it ({margin:.0f} readings fewer)",
                    ratio, margin)


def rescore(found: List[Candidate], points: np.ndarray, scans, reference, lmap: LocalizerMap,
            config) -> List[Candidate]:
    """The search's candidates (for the robot at odom pose ``reference``) without those where the
    robot's body would overlap a wall (closer than ``min_clearance`` to a non-free cell),
    re-ranked with the free-space evidence: from each score, the share (per endpoint of
    ``points``, times ``free_weight``) of the points the rays of ``scans`` saw through that land
    inside a wall there (an occupied cell at least two cells from the nearest free one, so that
    rays grazing a wall at the true place, off by the search's half-cell steps, do not count).
    ``config``: an :class:`.auto_localizer.AutoLocalizerConfig`."""
    cfg = config
    if found:
        # no place where the robot's body (radius 0.125 m) would be inside a wall: the
        # distance between cell centres to the nearest non-free cell of the candidate's cell
        # at least min_clearance (the search's own error is ~ a cell)
        room, _ = lmap.clearance_at([c.x for c in found], [c.y for c in found])
        found = [c for c, r in zip(found, room) if r >= cfg.min_clearance]
    if not found or cfg.free_weight == 0:
        return list(found)
    free = free_samples(scans, reference, cfg.max_range, cfg.free_spacing, cfg.free_margin)
    if not len(free):
        return list(found)
    info = lmap.info
    poses = np.array([(c.x, c.y, c.yaw) for c in found])
    world = compose(poses[:, None, :], np.column_stack([free, np.zeros(len(free))])[None, :, :])
    col, row = info.world_to_cell(world[..., 0], world[..., 1])
    inside = info.in_bounds(col, row)
    hits = np.zeros(col.shape, dtype=bool)
    hits[inside] = lmap.wall_depth()[row[inside], col[inside]] >= 1.5 * info.resolution
    penalty = cfg.free_weight * hits.sum(axis=1) / len(points)
    out = [replace(c, score=float(c.score - p)) for c, p in zip(found, penalty)]
    return sorted(out, key=lambda c: -c.score)
