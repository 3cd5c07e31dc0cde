"""costmap_2d's obstacle layer (no ROS): marking, ray-trace clearing, its memory of what it saw.

What a LaserScan may clear (upstream's semantics with ``inf_is_valid: false``, REP 117): a cell
is cleared only by a ray that passes through it to a valid return beyond — a finite reading in
``[range_min, range_max)`` — cut at ``raytrace_range`` and at the map edge (along the ray, as
upstream). NaN (no reading), -Inf and readings below ``range_min`` (too close: a depth camera's
blind zone) and finite readings at or above ``range_max`` clear nothing; +Inf (nothing within
range) clears to range_max only with ``inf_is_valid``. A scan clears only inside its own view:
the fan from angle_min to angle_max (half a beam wider each side) round the sensor's current
heading, so the corner of a cell that a ray at the fan's edge grazes is not cleared, nor is any
cell by a beam that lies outside the declared fan. What leaves the view therefore stays as it
was: a mark stays lethal for the planner until a valid ray passes through it, unless the
``out_of_view_decay_time`` (ours, not upstream; default 0 = off) is set.

The cells the layer has *seen* — cleared by a valid ray, marked, or under the footprint — are
kept in ``seen`` (beyond upstream): the one notion of "seen" of the costmap, which the local
planner's seen floor reads (docs/move_base.md, "Costmap memory").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.params import check_ranges, ranged

from .. import grid
from ..grid import GridInfo
from .costmap2d import (FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D, shift_grid,
                        update_with_max)
from .footprint import polygon_cells


@dataclass(frozen=True)
class ObservationSourceConfig:
    name: str
    topic: str = ""                        # default: the source name
    sensor_frame: str = ""                 # default: the message's frame
    observation_persistence: float = 0.0   # s an observation is kept (0: only the latest)
    expected_update_rate: float = 0.0      # s between messages before the source is stale (0: off)
    data_type: str = ranged("PointCloud", choices=("PointCloud", "PointCloud2", "LaserScan"))
    min_obstacle_height: float = 0.0       # m, in the global frame
    max_obstacle_height: float = 2.0       # m
    inf_is_valid: bool = False             # +Inf ranges clear (LaserScan)
    marking: bool = True
    clearing: bool = False
    obstacle_range: float = 2.5            # m: points farther are not marked
    raytrace_range: float = 3.0            # m: rays are cut here

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.topic:
            object.__setattr__(self, "topic", self.name)



@dataclass(frozen=True)
class ObstacleLayerConfig:
    enabled: bool = True
    footprint_clearing_enabled: bool = True
    max_obstacle_height: float = 2.0       # m
    combination_method: int = ranged(1, choices=(0, 1, 99))  # 0 overwrite, 1 maximum, 99 nothing
    track_unknown_space: bool = False      # unobserved cells stay 255
    observation_sources: str = ""          # space-separated source names
    obstacle_range: float = 2.5            # m, default for the sources
    raytrace_range: float = 3.0            # m, default for the sources
    # ours, not upstream: a mark out of every observation's view (fan and range) for this long
    # is forgotten [s]; 0 (default): marks stay until a valid ray clears them, as upstream
    out_of_view_decay_time: float = ranged(0.0, ge=0)
    # ours, not upstream: each mark also makes the cells behind it, along its beam, lethal for
    # this depth [m] (the obstacle's side the sensor cannot see), unless a ray of the same
    # observation crossed them; a later ray through them clears them as any mark. 0 (default):
    # only the cell of the return is marked, as upstream
    shadow_depth: float = ranged(0.0, ge=0)
    sources: Tuple[ObservationSourceConfig, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass
class Observation:
    """Points seen by one sensor message, in the costmap's global frame.

    ``points`` (N, 3) [m] are the returns (already filtered to the source's height limits by
    :meth:`ObstacleLayer.add_observation`); ``origin`` (3,) is the sensor position; ``fan``
    (bearing of the view's centre line [rad] in the global frame, half its width [rad]) is the
    sensor's view for a LaserScan, None (no limit) for a point cloud.
    """

    origin: np.ndarray
    points: np.ndarray
    stamp: float
    obstacle_range: float
    raytrace_range: float
    fan: Optional[Tuple[float, float]] = None

class PendingObservation:
    """An observation that is made (``make()``) only when the layer uses it: a LaserScan is
    projected at the costmap update, not on arrival. The Kinect's scans come at 30 Hz and the
    costmaps update at 5 and 2 Hz; with observation_persistence 0 only the latest is ever used."""

    __slots__ = ("stamp", "make")

    def __init__(self, stamp: float, make) -> None:
        self.stamp = stamp
        self.make = make


class ObservationBuffer:
    """The observations of one source kept for observation_persistence seconds (0: the latest)."""

    def __init__(self, config: ObservationSourceConfig) -> None:
        self.config = config
        self._items: List[object] = []     # Observation or PendingObservation
        self.last_updated: Optional[float] = None

    @property
    def observations(self) -> List[Observation]:
        """The kept observations (pending ones made now: :meth:`make_pending`)."""
        self.make_pending()
        return self._items

    def make_pending(self) -> List[str]:
        """Make the pending observations (once); one that cannot be made is dropped. Returns
        what went wrong (one message per dropped observation)."""
        errors = []
        if any(isinstance(o, PendingObservation) for o in self._items):
            made = []
            for o in self._items:
                if isinstance(o, PendingObservation):
                    try:
                        o = o.make()
                    except (ValueError, TypeError, IndexError) as err:
                        errors.append(f"{self.config.name}: observation dropped: {err}")
                        continue
                made.append(o)
            self._items = made
        return errors

    @observations.setter
    def observations(self, value: List[Observation]) -> None:
        self._items = list(value)

    def add(self, obs, now: float) -> None:
        """Keep ``obs`` (an Observation or a PendingObservation)."""
        if self.config.observation_persistence <= 0.0:
            self._items = [obs]
        else:
            self._items.append(obs)
        self.last_updated = now
        self.purge(now)

    def purge(self, now: float) -> None:
        if self.config.observation_persistence > 0.0 and self._items:
            keep = [o for o in self._items[:-1]
                    if now - o.stamp <= self.config.observation_persistence]
            self._items = keep + [self._items[-1]]

    def is_current(self, now: float) -> bool:
        if self.config.expected_update_rate == 0.0:
            return True
        if self.last_updated is None:
            return False
        return now - self.last_updated <= self.config.expected_update_rate


def beam_reach(ranges: Sequence[float], range_min: float, range_max: float,
               inf_is_valid: bool) -> np.ndarray:
    """How far [m] each LaserScan beam saw, NaN where it saw nothing: the costmap's rule of what
    a beam observes (REP 117, upstream's laser_geometry projection).

    A finite reading in [range_min, range_max) saw up to it; with ``inf_is_valid`` +Inf saw to
    range_max - 1e-4 (upstream's epsilon); NaN, -Inf, readings below range_min (a depth
    camera's blind zone) and finite readings at or above range_max saw nothing.
    """
    r = np.asarray(ranges, dtype=float)
    if inf_is_valid:
        r = np.where(np.isposinf(r), range_max - 1e-4, r)
    ok = np.isfinite(r) & (r >= range_min) & (r < range_max)
    return np.where(ok, r, np.nan)


def scan_points(ranges: Sequence[float], angle_min: float, angle_increment: float,
                range_min: float, range_max: float, inf_is_valid: bool) -> np.ndarray:
    """(N, 2) points [m] in the sensor frame of a LaserScan, as laser_geometry projects them:
    one per beam that saw something (:func:`beam_reach`), at its reach."""
    r = beam_reach(ranges, range_min, range_max, inf_is_valid)
    angles = angle_min + angle_increment * np.arange(r.size)
    ok = np.isfinite(r)
    return np.column_stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])])


def scan_fan(sensor_pose: np.ndarray, angle_min: float, angle_max: float,
             angle_increment: float) -> Optional[Tuple[float, float]]:
    """The view of a LaserScan in the global frame: (bearing of its centre line, half width)
    [rad], half a beam wider each side (a beam covers its bearing +- half an increment).

    ``sensor_pose`` is the 4x4 pose of the scan's frame in the global frame. None when the fan
    covers every bearing (>= 360 deg) or the sensor looks straight up or down."""
    half = 0.5 * abs(angle_max - angle_min) + 0.5 * abs(angle_increment)
    if not math.isfinite(half) or half >= math.pi:
        return None
    mid = 0.5 * (angle_min + angle_max)
    d = np.asarray(sensor_pose, dtype=float)[:3, :3] @ np.array([math.cos(mid), math.sin(mid), 0.0])
    if math.hypot(d[0], d[1]) < 1e-6:
        return None
    return math.atan2(d[1], d[0]), half


def in_fan(info: GridInfo, rows: np.ndarray, cols: np.ndarray, origin, fan: Tuple[float, float],
           reach: float = math.inf) -> np.ndarray:
    """Bool mask: cell centres within the view ``fan`` from ``origin`` and ``reach`` [m] of it;
    the cells within one cell of the origin count as inside (the sensor's own cell)."""
    rows, cols = np.asarray(rows), np.asarray(cols)
    if rows.size > 64:
        # many entries (the cells of every ray, most of them several times): decide each cell
        # of their bounding window once and look the entries up
        r0, c0 = int(rows.min()), int(cols.min())
        h, w = int(rows.max()) - r0 + 1, int(cols.max()) - c0 + 1
        if h * w < rows.size:
            wr, wc = np.mgrid[r0:r0 + h, c0:c0 + w]
            return in_fan(info, wr.ravel(), wc.ravel(), origin, fan, reach).reshape(h, w)[rows - r0, cols - c0]
    x, y = info.cell_to_world(cols, rows)
    vx, vy = x - float(origin[0]), y - float(origin[1])
    centre, half = fan
    # |angle to the centre line| <= half: cos(angle) >= cos(half), by dot products (half < pi)
    dot = vx * math.cos(centre) + vy * math.sin(centre)
    d2 = vx * vx + vy * vy
    inside = dot >= math.cos(half) * np.sqrt(d2)
    return (inside & (d2 <= reach * reach)) | (d2 <= info.resolution ** 2)


class ObstacleLayer:
    """Marks sensor returns as lethal and clears the cells the rays crossed (module docstring)."""

    kind = "obstacle"

    def __init__(self, name: str, config: ObstacleLayerConfig = ObstacleLayerConfig()) -> None:
        self.name = name
        self.config = config
        self.buffers: Dict[str, ObservationBuffer] = {s.name: ObservationBuffer(s) for s in config.sources}
        self.grid: Optional[np.ndarray] = None
        # beyond upstream: the cells this layer has observed (cleared, marked or under the
        # footprint), whatever track_unknown_space says; the local planner's seen floor
        self.seen: Optional[np.ndarray] = None
        # with out_of_view_decay_time: time [s] each cell was last marked or in a view
        self.in_view_time: Optional[np.ndarray] = None
        self.info: Optional[GridInfo] = None
        self.warnings: List[str] = []      # for the node to log (throttled)

    @property
    def default_value(self) -> int:
        return NO_INFORMATION if self.config.track_unknown_space else FREE_SPACE

    def add_observation(self, source: str, origin, points, stamp: float, now: float,
                        fan: Optional[Tuple[float, float]] = None) -> None:
        """Buffer points (N, 3) [m, global frame] seen from ``origin`` (x, y, z) by ``source``;
        ``fan`` limits what they clear to the sensor's view (:func:`scan_fan`)."""
        buf = self.buffers[source]
        buf.add(self._observation(buf.config, origin, points, stamp, fan), now)

    @staticmethod
    def _observation(s: ObservationSourceConfig, origin, points, stamp: float,
                     fan: Optional[Tuple[float, float]]) -> Observation:
        """The Observation of points (N, 3) seen from ``origin``: the non-finite ones and those
        outside the source's height limits dropped."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(1)]
        pts = pts[(pts[:, 2] >= s.min_obstacle_height) & (pts[:, 2] <= s.max_obstacle_height)]
        return Observation(np.asarray(origin, dtype=float), pts, stamp, s.obstacle_range,
                           s.raytrace_range, fan)

    def add_scan(self, source: str, ranges: Sequence[float], angle_min: float, angle_increment: float,
                 range_min: float, range_max: float, sensor_pose: np.ndarray, stamp: float, now: float,
                 angle_max: Optional[float] = None) -> None:
        """Buffer a LaserScan whose frame has the 4x4 pose ``sensor_pose`` in the global frame
        (the projection of laser_geometry, :func:`scan_points`; the fan of ``angle_min`` ..
        ``angle_max``, by default the last beam's angle, limits what it clears)."""
        s = self.buffers[source].config
        r = np.asarray(ranges, dtype=float).ravel()
        if angle_max is None:
            angle_max = angle_min + angle_increment * max(r.size - 1, 0)
        lo, hi = min(angle_min, angle_max), max(angle_min, angle_max)
        beams = angle_min + angle_increment * np.arange(r.size)
        outside = int(((beams < lo - 0.5 * abs(angle_increment) - 1e-9)
                       | (beams > hi + 0.5 * abs(angle_increment) + 1e-9)).sum())
        if outside:
            self.warnings.append(f"{self.name}: {source}: {outside} of {r.size} beams lie outside the "
                                 f"scan's angle_min..angle_max ({angle_min:.3f}..{angle_max:.3f} rad): "
                                 "they mark but clear nothing")
        r = r.copy()                                     # the caller may reuse its arrays
        m = np.array(sensor_pose, dtype=float)

        def make() -> Observation:
            local = scan_points(r, angle_min, angle_increment, range_min, range_max, s.inf_is_valid)
            world = np.column_stack([local, np.zeros(len(local))]) @ m[:3, :3].T + m[:3, 3]
            return self._observation(s, m[:3, 3], world, stamp,
                                     scan_fan(m, angle_min, angle_max, angle_increment))

        # projected when an update uses it (most scans are replaced by the next one before)
        self.buffers[source].add(PendingObservation(stamp, make), now)

    def is_current(self, now: float) -> bool:
        return all(b.is_current(now) for b in self.buffers.values())

    def _match(self, master: Costmap2D) -> None:
        if self.grid is None or self.info is None:
            self.info = master.info
            self.grid = np.full(master.info.shape, self.default_value, dtype=np.uint8)
            return
        if self.info == master.info:
            return
        old, new = self.info, master.info
        if (old.resolution == new.resolution and old.shape == new.shape):
            cell_ox = int(round((new.origin_x - old.origin_x) / new.resolution))
            cell_oy = int(round((new.origin_y - old.origin_y) / new.resolution))
            self.grid = shift_grid(self.grid, cell_ox, cell_oy, self.default_value)
            if self.seen is not None:
                self.seen = shift_grid(self.seen, cell_ox, cell_oy, False)
            if self.in_view_time is not None:
                self.in_view_time = shift_grid(self.in_view_time, cell_ox, cell_oy, -np.inf)
        else:
            self.grid = np.full(new.shape, self.default_value, dtype=np.uint8)
            self.seen = self.in_view_time = None
        self.info = new

    def reset(self) -> None:
        if self.grid is not None:
            self.grid.fill(self.default_value)
            self.seen = self.in_view_time = None
        for b in self.buffers.values():
            b.observations = []

    def clear_outside(self, mask_keep: np.ndarray) -> None:
        """Set every cell outside ``mask_keep`` to NO_INFORMATION (clear_costmap_recovery).

        ``seen`` is kept for the floor: the recovery forgets obstacles that may have gone, not
        the floor; but a forgotten mark was never seen free, so its cell is no longer seen (the
        local planner must not back onto it)."""
        if self.grid is not None and self.grid.shape == mask_keep.shape:
            if self.seen is not None and self.seen.shape == mask_keep.shape:
                self.seen[~mask_keep & (self.grid == LETHAL_OBSTACLE)] = False
            self.grid[~mask_keep] = NO_INFORMATION

    def _see(self, rows: np.ndarray, cols: np.ndarray) -> None:
        """Mark cells observed (``seen`` is made on the first observation)."""
        if self.seen is None:
            self.seen = np.zeros(self.grid.shape, dtype=bool)
        self.seen[rows, cols] = True

    def raytrace(self, info: GridInfo, obs: Observation, cleared: Optional[np.ndarray] = None) -> None:
        """Clear the cells crossed by the rays from the sensor to each point (end cell kept),
        within the observation's fan."""
        ox, oy = float(obs.origin[0]), float(obs.origin[1])
        oc, orow = info.world_to_cell(ox, oy)
        if not info.in_bounds(oc, orow):
            self.warnings.append(f"{self.name}: sensor origin ({ox:.2f}, {oy:.2f}) is outside the "
                                 "costmap; not clearing with it")
            return
        if obs.points.size == 0:
            return
        dx, dy = obs.points[:, 0] - ox, obs.points[:, 1] - oy
        d = np.hypot(dx, dy)
        scale = np.where(d > obs.raytrace_range, obs.raytrace_range / np.maximum(d, 1e-12), 1.0)
        # a ray leaving the map is shortened along itself to the last cell inside (as upstream),
        # keeping its direction
        eps = 1e-6 * info.resolution
        lo_x, hi_x = info.origin_x + eps, info.origin_x + info.size_x - eps
        lo_y, hi_y = info.origin_y + eps, info.origin_y + info.size_y - eps
        with np.errstate(divide="ignore", invalid="ignore"):
            for o, dv, lo, hi in ((ox, dx, lo_x, hi_x), (oy, dy, lo_y, hi_y)):
                end = o + dv * scale
                limit = np.where(end < lo, (lo - o) / dv, np.where(end > hi, (hi - o) / dv, np.inf))
                scale = np.minimum(scale, np.maximum(limit, 0.0))
        x1, y1 = ox + dx * scale, oy + dy * scale
        cols, rows, ray = grid.trace_rays(info, ox, oy, x1, y1)
        if obs.fan is not None:
            keep = in_fan(info, rows, cols, obs.origin, obs.fan)
            cols, rows, ray = cols[keep], rows[keep], ray[keep]
        # beyond upstream: a ray clears a lethal cell only through its middle (its centre within
        # a quarter cell of the ray). A ray that clips the corner of a marked cell passes beside
        # the obstacle in it: the end of a thin board, seen from the front, was erased so by the
        # rays passing beside it once its end was out of view (bench/obstacle_battery.py).
        # Other cells clear as before (every cell a ray crosses)
        lethal = self.grid[rows, cols] == LETHAL_OBSTACLE
        if lethal.any():
            cx, cy = info.cell_to_world(cols[lethal], rows[lethal])
            ux, uy = (x1 - ox)[ray[lethal]], (y1 - oy)[ray[lethal]]
            off = np.abs((cx - ox) * uy - (cy - oy) * ux) / np.maximum(np.hypot(ux, uy), 1e-12)
            keep = np.ones(len(rows), dtype=bool)
            keep[np.flatnonzero(lethal)[off > 0.25 * info.resolution]] = False
            cols, rows = cols[keep], rows[keep]
        self.grid[rows, cols] = FREE_SPACE
        self._see(rows, cols)
        if cleared is not None:
            cleared[rows, cols] = True

    def mark(self, info: GridInfo, obs: Observation) -> Tuple[np.ndarray, np.ndarray]:
        """Mark the returns within obstacle_range lethal; (rows, cols) of the marked cells."""
        if obs.points.size == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        d2 = (obs.points[:, 0] - obs.origin[0]) ** 2 + (obs.points[:, 1] - obs.origin[1]) ** 2
        pts = obs.points[(d2 < obs.obstacle_range ** 2)
                         & (obs.points[:, 2] <= self.config.max_obstacle_height)]
        cols, rows = info.world_to_cell(pts[:, 0], pts[:, 1])
        ok = info.in_bounds(cols, rows)
        self.grid[rows[ok], cols[ok]] = LETHAL_OBSTACLE
        self._see(rows[ok], cols[ok])
        return rows[ok], cols[ok]

    def shadow(self, info: GridInfo, obs: Observation, cleared: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """``shadow_depth``: the cells behind each marked return along its beam (to the depth,
        within the map) become lethal unless a ray of this update crossed them; they are not
        seen (occluded). (rows, cols) of the cells marked."""
        empty = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        if obs.points.size == 0:
            return empty
        ox, oy = float(obs.origin[0]), float(obs.origin[1])
        d2 = (obs.points[:, 0] - ox) ** 2 + (obs.points[:, 1] - oy) ** 2
        pts = obs.points[(d2 < obs.obstacle_range ** 2) & (d2 > 0.0)
                         & (obs.points[:, 2] <= self.config.max_obstacle_height)]
        if not len(pts):
            return empty
        d = np.hypot(pts[:, 0] - ox, pts[:, 1] - oy)
        ux, uy = (pts[:, 0] - ox) / d, (pts[:, 1] - oy) / d
        depth = self.config.shadow_depth
        # clipped to the map along the beam (a shadow never bends)
        eps = 1e-6 * info.resolution
        end = np.full(len(pts), depth)
        with np.errstate(divide="ignore", invalid="ignore"):
            for p, u, lo, hi in ((pts[:, 0], ux, info.origin_x + eps, info.origin_x + info.size_x - eps),
                                 (pts[:, 1], uy, info.origin_y + eps, info.origin_y + info.size_y - eps)):
                limit = np.where(u > 0, (hi - p) / u, np.where(u < 0, (lo - p) / u, np.inf))
                end = np.minimum(end, np.maximum(limit, 0.0))
        x1, y1 = pts[:, 0] + ux * end, pts[:, 1] + uy * end
        inside = info.in_bounds(*info.world_to_cell(pts[:, 0], pts[:, 1]))
        cols, rows, _ = grid.trace_rays(info, pts[inside, 0], pts[inside, 1], x1[inside], y1[inside])
        keep = ~cleared[rows, cols]
        rows, cols = rows[keep], cols[keep]
        self.grid[rows, cols] = LETHAL_OBSTACLE
        return rows, cols

    def _decay(self, info: GridInfo, marked: List[Tuple[np.ndarray, np.ndarray]], now: float) -> None:
        """out_of_view_decay_time: forget the marks out of every current view for that long."""
        if self.in_view_time is None:
            self.in_view_time = np.full(self.grid.shape, -np.inf)
        for rows, cols in marked:
            self.in_view_time[rows, cols] = now
        rows, cols = np.nonzero(self.grid == LETHAL_OBSTACLE)
        if rows.size == 0:
            return
        for buf in self.buffers.values():
            for obs in buf.observations:
                if obs.fan is None:     # a point cloud's view is unknown: its marks only
                    continue
                reach = max(obs.obstacle_range, obs.raytrace_range)
                view = in_fan(info, rows, cols, obs.origin, obs.fan, reach)
                self.in_view_time[rows[view], cols[view]] = now
        stale = now - self.in_view_time[rows, cols] > self.config.out_of_view_decay_time
        self.grid[rows[stale], cols[stale]] = self.default_value
        if self.seen is not None:           # a decayed mark was never seen free
            self.seen[rows[stale], cols[stale]] = False

    def update_costs(self, master: Costmap2D, now: float = 0.0, footprint_world=None, **_) -> None:
        self._match(master)
        if not self.config.enabled:
            return
        info = master.info
        for buf in self.buffers.values():
            buf.purge(now)
            self.warnings.extend(buf.make_pending())     # scans are projected here, not on arrival
        cleared = np.zeros(self.grid.shape, dtype=bool) if self.config.shadow_depth > 0 else None
        for buf in self.buffers.values():       # clearing first, then marking, as upstream
            if buf.config.clearing:
                for obs in buf.observations:
                    self.raytrace(info, obs, cleared)
        marked = []
        for buf in self.buffers.values():
            if buf.config.marking:
                for obs in buf.observations:
                    marked.append(self.mark(info, obs))
                    if cleared is not None:
                        marked.append(self.shadow(info, obs, cleared))
        if footprint_world is not None:
            cols, rows = polygon_cells(info, footprint_world)
            if self.config.footprint_clearing_enabled:
                self.grid[rows, cols] = FREE_SPACE
            self._see(rows, cols)          # where the robot stands is floor, cleared or not
        if self.config.out_of_view_decay_time > 0.0:
            self._decay(info, marked, now)
        method = self.config.combination_method
        if method == 1:
            update_with_max(master.data, self.grid)
        elif method == 0:
            known = self.grid != NO_INFORMATION
            master.data[known] = self.grid[known]
