"""Scans as point sets: the endpoints of many scans in one frame, and the space their rays saw through.

A scan here is ``(odom pose (x, y, yaw) of the beams' origin, beam headings relative to its
heading [rad], ranges [m])`` with NaN = no reading, +Inf = nothing within range, -Inf =
something too near (depthimage_to_laserscan's ``use_inf``). :func:`stitch_scans` puts the
endpoints of a turn's scans (and the legs between turns) into the frame of one reference odometry
pose, thinned to one point per voxel: the point set :class:`.global_search.GlobalSearch` scores.
:func:`free_samples` gives the points the rays passed through before their readings (the
free-space evidence of :mod:`.decision`). No ROS.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from diffbot_base.geometry import compose, inverse

__all__ = ["free_samples", "seen_reach", "stitch_scans"]


def stitch_scans(scans, reference_pose, voxel: Optional[float] = 0.05,
                 max_range: Optional[float] = None) -> np.ndarray:
    """Endpoints of several scans as one (N, 2) point set in the frame of ``reference_pose``.

    ``scans``: iterable of (odom pose (x, y, yaw) of the base at that scan, beam headings
    relative to the base heading [rad] (array), ranges [m] (array)). NaN (no reading), +/-inf
    (nothing within range), ranges <= 0 and, with ``max_range``, ranges beyond it are dropped.
    Each endpoint is taken from its scan's odom pose into the frame of ``reference_pose`` (an
    odom pose, normally the latest one). ``voxel`` (> 0): one point per voxel x voxel cell of the
    reference frame, the mean of the endpoints in it (deterministic; None or 0: no thinning).
    """
    ref_inv = inverse(np.asarray(reference_pose, dtype=float))
    chunks = []
    for i, scan in enumerate(scans):
        pose, headings, ranges = scan
        headings = np.asarray(headings, dtype=float).ravel()
        ranges = np.asarray(ranges, dtype=float).ravel()
        if headings.shape != ranges.shape:
            raise ValueError(f"scan {i}: {headings.size} beam headings but {ranges.size} ranges")
        ok = np.isfinite(ranges) & np.isfinite(headings) & (ranges > 0.0)
        if max_range is not None:
            ok &= ranges <= max_range
        if not ok.any():
            continue
        r, a = ranges[ok], headings[ok]
        rel = compose(ref_inv, np.asarray(pose, dtype=float))              # scan base in reference
        local = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)], axis=-1)
        chunks.append(compose(rel, local)[:, :2])
    if not chunks:
        return np.zeros((0, 2))
    pts = np.concatenate(chunks)
    if voxel is None or voxel <= 0:
        return pts
    keys = np.floor(pts / voxel).astype(np.int64)
    _, first, inv, counts = np.unique(keys, axis=0, return_index=True, return_inverse=True,
                                      return_counts=True)
    inv = inv.ravel()
    sums = np.zeros((counts.size, 2))
    np.add.at(sums, inv, pts)
    means = sums / counts[:, None]
    return means[np.argsort(first, kind="stable")]      # in order of first appearance


def seen_reach(ranges: np.ndarray, max_range: float) -> np.ndarray:
    """How far [m] each ray saw through: its reading capped at ``max_range`` (+Inf: ``max_range``;
    NaN and -Inf saw nothing: 0)."""
    r = ranges
    return np.where(r == np.inf, max_range, np.where(np.isfinite(r), np.minimum(r, max_range), 0.0))


def free_samples(scans, reference, max_range: float, spacing: float, margin: float,
                 voxel: float = 0.1) -> np.ndarray:
    """Points the scans saw through, (N, 2) in the frame of ``reference``: every ``spacing`` along
    each ray from ``spacing`` up to ``margin`` short of its reading (+Inf: of ``max_range``; NaN
    and -Inf rays saw nothing). At the true place none of them lies in a wall."""
    pseudo = []
    for pose, headings, ranges in scans:
        r = np.asarray(ranges, dtype=float)
        h = np.asarray(headings, dtype=float)
        reach = seen_reach(r, max_range) - margin
        for d in np.arange(spacing, max_range, spacing):
            sel = reach >= d
            if sel.any():
                pseudo.append((pose, h[sel], np.full(int(sel.sum()), d)))
    return stitch_scans(pseudo, reference, voxel=voxel) if pseudo else np.zeros((0, 2))
