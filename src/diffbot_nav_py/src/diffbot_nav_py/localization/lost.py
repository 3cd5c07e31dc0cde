"""Is the robot lost? The scan fit at the localiser's estimate, over a time window (no rospy).

A kidnapped or badly slipped robot keeps a confident amcl estimate at the old place: the cloud is
tight, only the scans no longer fit the map there. :class:`LostMonitor` keeps, per scan, how many
finite readings lie within ``tolerance`` of an occupied map cell at the estimated pose
(:class:`ScanFit`), and calls the robot lost once the share over
the last ``lost_time`` seconds stays below ``lost_fit`` with at least ``min_points`` readings in
the window, and only while the robot moves (at least ``min_motion`` m or ``min_turn`` rad within
the window). An unmapped obstacle filling the view (a person the robot waits behind) lowers the
fit while the robot stands; a window of several seconds, a low share and the motion rule keep that
from counting as lost.
"""
from __future__ import annotations

from collections import deque
from typing import Deque, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle

from ..evaluation import distance_lookup
from ..mapio import OccupancyMap


class ScanFit:
    """How well scans fit a map at given poses: the share of the finite readings whose endpoint lies
    within ``tolerance`` of an occupied cell. At the true pose they fit within the map's error; at
    a wrong one (a kidnapped robot's old place) most endpoints miss."""

    def __init__(self, occupied: np.ndarray, info, tolerance: float = 0.2) -> None:
        self.occupied = np.asarray(occupied, dtype=bool)
        self.info = info
        self.tolerance = float(tolerance)

    def fit(self, scans) -> tuple:
        """scans: iterable of (pose in the map frame, beam headings, ranges). Returns (share of
        finite readings that fit, their count); (nan, 0) when there is no finite reading."""
        xs, ys = [], []
        for (x, y, yaw), headings, ranges in scans:
            headings, ranges = np.asarray(headings, dtype=float), np.asarray(ranges, dtype=float)
            ok = np.isfinite(ranges)
            xs.append(x + ranges[ok] * np.cos(yaw + headings[ok]))
            ys.append(y + ranges[ok] * np.sin(yaw + headings[ok]))
        ex = np.concatenate(xs) if xs else np.zeros(0)
        if ex.size == 0:
            return float("nan"), 0
        d = distance_lookup(self.occupied, self.info, ex, np.concatenate(ys))   # inf off the map
        return float((d <= self.tolerance).mean()), int(ex.size)


class LostMonitor:
    def __init__(self, occupancy_map: OccupancyMap, lost_fit: float = 0.25, lost_time: float = 10.0,
                 min_points: int = 100, tolerance: float = 0.2, min_motion: float = 0.5,
                 min_turn: float = 1.5) -> None:
        if not 0.0 < lost_fit < 1.0:
            raise ValueError(f"lost_fit must be in (0, 1), got {lost_fit!r}")
        if not lost_time > 0.0:
            raise ValueError(f"lost_time must be > 0, got {lost_time!r}")
        self.fit = ScanFit(occupancy_map.occupied, occupancy_map.info, tolerance)
        self.lost_fit, self.lost_time, self.min_points = float(lost_fit), float(lost_time), int(min_points)
        self.min_motion, self.min_turn = float(min_motion), float(min_turn)
        self._rows: Deque[Tuple[float, int, int, float, float, float]] = deque()
        # (t, readings that fit, readings, x, y, yaw at the estimate)

    def reset(self) -> None:
        self._rows.clear()

    def share(self) -> Optional[float]:
        """Share of the window's readings that fit (None without readings)."""
        total = sum(r[2] for r in self._rows)
        return sum(r[1] for r in self._rows) / total if total else None

    def moved(self) -> bool:
        """Whether the robot moved at least min_motion or turned min_turn within the window."""
        if len(self._rows) < 2:
            return False
        p = np.array([r[3:] for r in self._rows])
        path = float(np.hypot(*np.diff(p[:, :2], axis=0).T).sum())
        turn = float(np.abs(wrap_angle(np.diff(p[:, 2]))).sum())
        return path >= self.min_motion or turn >= self.min_turn

    def add(self, t: float, pose_in_map: Sequence[float], headings, ranges) -> bool:
        """Add a scan at the estimated pose; True when the robot counts as lost."""
        if self._rows and t < self._rows[-1][0]:
            self.reset()                                   # time went back (bag loop, sim reset)
        share, count = self.fit.fit([(tuple(pose_in_map), np.asarray(headings), np.asarray(ranges))])
        if count:
            self._rows.append((float(t), int(round(share * count)), int(count),
                               float(pose_in_map[0]), float(pose_in_map[1]), float(pose_in_map[2])))
        while self._rows and t - self._rows[0][0] > self.lost_time:
            self._rows.popleft()
        if not self._rows or self._rows[-1][0] - self._rows[0][0] < 0.8 * self.lost_time:
            return False
        total = sum(r[2] for r in self._rows)
        return total >= self.min_points and self.share() < self.lost_fit and self.moved()
