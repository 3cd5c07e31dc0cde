"""Collision monitor: an independent safety check of each velocity command on raw range points.

Pure numpy, no ROS, no map and no localisation: the points are the latest scan in the robot's
base frame, so the check acts even when the costmaps are stale. Zones are polygons derived from
the footprint (after Nav2's collision_monitor):

- **stop**: the footprint padded by ``stop_margin``. With ``min_points`` or more points inside it
  the command is replaced by zero — unless the command moves the robot away from those points
  (clearance grows over one simulation step and no collision is predicted), so it can back out.
- **slowdown**: the footprint padded by ``slowdown_margin``; points inside scale the command by
  ``slowdown_ratio``.
- **approach**: the footprint is moved along the commanded arc for ``time_before_collision``
  seconds in steps of ``simulation_time_step``; if it would touch a point after t_c seconds the
  command is scaled by t_c / time_before_collision (the robot keeps that time in hand), and
  stopped when t_c is within one step.
Scaling keeps the ratio of v to omega, so the robot stays on the planned arc.

**Stale data** (a loaded CPU): a scan counts for the time it was measured (its stamp,
:func:`scan_time`), not the time it arrived, so ``source_timeout`` is its age, as in Nav2; and the
predicted time to collision is shortened by that age (the robot has been moving on the command
since the scan was taken). A starved machine thus slows the robot and then stops it.

Two guards against a sensor that cannot see (:meth:`CollisionMonitor.update_scan`):

- **blind scans**: a scan with more than ``max_nan_fraction`` of NaN beams (no valid reading,
  REP 117) does not count as data; after ``source_timeout`` without a trusted scan the monitor
  stops the robot (``no_data``), as it does when the scan is silent — except that while blind
  scans keep coming, turning on the spot and backing away pass, and a forward arc is reduced to
  its turn on the spot (a robot nose to nose with an obstacle that fills the view must be able
  to turn away).
- **near memory**: a depth camera sees nothing closer than its minimum range (the Kinect's
  0.45 m), so an obstacle the robot approaches vanishes from the scan (NaN) just before contact.
  Points seen within ``near_memory_range`` of the base are kept in the odometry frame while the
  following scans cannot see them (beams near their bearing NaN, -Inf, closer than range_min,
  or short of them: occluded); when 3/4 of the beams within 0.05 rad of their bearing read at
  or beyond them (or +Inf: free to range_max) they are dropped. Points out of the field of
  view are kept for ``near_memory_time`` after they were last in it: nothing can tell whether
  they are still there.
- **seen floor** (``blind_reverse: false``): a forward-looking sensor never sees what is behind
  the robot, and a planner allowed to back up (the thesis's ``min_vel_x: -0.15``) can reverse a
  long way, blind. The monitor keeps, in the odometry frame, the floor the scan has seen free
  and the floor under the footprint, for ``near_memory_time``. What a beam saw is the costmap's
  rule (``costmap.obstacle.beam_reach``, with ``inf_is_valid`` as the costmap's observation
  source: NaN, -Inf and readings outside [range_min, range_max) saw nothing), its ray ends
  SEEN_SHORT before the reading and at SEEN_REACH, and only cells inside the scan's fan count
  (``costmap.obstacle.in_fan``): one notion of "seen" with the costmap and the local planner's
  seen floor (docs/move_base.md, "Costmap memory"). A command that backs up is reduced to
  its turn on the spot while the footprint's outline along the command
  (``time_before_collision``) leaves that floor. The default ``true`` checks reversing against
  the known points only (config/collision_monitor.yaml keeps it: docs/safety.md says why).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

import numpy as np
import yaml

from diffbot_base.kinematics import integrate_arc
from diffbot_base.params import check_ranges, frame_field, param_error, ranged

from ..costmap.costmap2d import shift_grid
from ..costmap.obstacle import beam_reach, in_fan, scan_fan
from ..costmap.footprint import outline_points, place, polygon_cells
from ..grid import GridInfo, trace_rays

THESIS_FOOTPRINT = [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]

FREE, SLOWDOWN, APPROACH, STOP, NO_DATA = "free", "slowdown", "approach", "stop", "no_data"
BLIND_REVERSE = "blind_reverse"     # backing up onto floor not seen free: only the turn is sent


def scan_time(stamp: float, now: float) -> float:
    """The time [s] a scan stamped ``stamp`` counts for at ``now``: its stamp, or ``now`` when it
    has none (0) or claims to come from the future (a clock ahead of this one)."""
    return now if stamp <= 0.0 or stamp > now or not np.isfinite(stamp) else float(stamp)


def pad_polygon(polygon: np.ndarray, padding: float) -> np.ndarray:
    """costmap_2d's padFootprint: each vertex moved outwards by ``padding`` along both axes."""
    polygon = np.asarray(polygon, dtype=float)
    return polygon + np.sign(polygon) * padding


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Bool (..., N) mask of 2-D points (..., N, 2) inside a simple polygon (M, 2) (even-odd rule)."""
    points = np.asarray(points, dtype=float)
    px, py = points[..., 0, None], points[..., 1, None]          # (..., N, 1)
    x1, y1 = polygon[:, 0], polygon[:, 1]                          # (M,)
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    crosses = (y1 > py) != (y2 > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
    return (crosses & (px < x_at)).sum(axis=-1) % 2 == 1


def distance_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance (N,) from points (N, 2) to a polygon's area: 0 inside, else to the nearest edge."""
    points = np.asarray(points, dtype=float)
    a = polygon[None, :, :]
    b = np.roll(polygon, -1, axis=0)[None, :, :]
    p = points[:, None, :]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    nearest = a + t[..., None] * ab
    dist = np.sqrt(((p - nearest) ** 2).sum(-1)).min(axis=1)
    return np.where(points_in_polygon(points, polygon), 0.0, dist)


@dataclass(frozen=True)
class CollisionMonitorConfig:
    # [m]; also costmap_2d's string form "[[x, y], ...]"
    footprint: List[List[float]] = field(default_factory=lambda: [list(p) for p in THESIS_FOOTPRINT])
    stop_margin: float = ranged(0.05, ge=0)       # stop zone = footprint padded by this [m]
    slowdown_margin: float = ranged(0.25, ge=0)   # slowdown zone = footprint padded by this [m]
    slowdown_ratio: float = ranged(0.4, gt=0, le=1)  # speed factor in the slowdown zone
    time_before_collision: float = ranged(1.5, ge=0)  # approach horizon [s]; 0 disables the approach check
    simulation_time_step: float = ranged(0.1, gt=0)   # approach simulation step [s]
    min_points: int = ranged(2, ge=1)             # points needed in a zone to act (noise rejection)
    source_timeout: float = ranged(0.5, gt=0)     # scan older than this (by its stamp) -> stop [s]
    cmd_vel_timeout: float = ranged(0.5, gt=0)    # a command older than this is not re-checked on new scans [s]
    base_frame_id: str = frame_field("base_link", required=False)
    transform_tolerance: float = 0.5      # tf lookup timeout for the laser pose [s]
    max_nan_fraction: float = ranged(0.9, ge=0, le=1)  # scans with more NaN beams than this are blind (1: off)
    near_memory_range: float = ranged(1.0, ge=0)  # remember unseen points this close to the base [m] (0: off)
    near_memory_time: float = ranged(2.0, ge=0)   # ... and out of view for at most this long [s]
    odom_frame_id: str = frame_field("odom", required=False)  # frame the near memory is kept in (odometry, no map)
    blind_reverse: bool = True            # False: back up only onto floor seen free (seen floor)
    inf_is_valid: bool = False            # seen floor: +Inf saw free to range_max (as the costmap's source)

    def __post_init__(self) -> None:
        check_ranges(self)
        fp = self.footprint
        if isinstance(fp, str):
            try:
                fp = yaml.safe_load(fp)
            except yaml.YAMLError:
                pass                      # rejected below, with the string in the message
        if not (isinstance(fp, (list, tuple)) and len(fp) >= 3 and
                all(isinstance(p, (list, tuple)) and len(p) == 2 for p in fp)):
            raise param_error("footprint", "a list of >= 3 [x, y] points", self.footprint)
        object.__setattr__(self, "footprint", fp)
        if not self.slowdown_margin >= self.stop_margin:
            raise param_error("slowdown_margin", ">= 'stop_margin'", self.slowdown_margin)


@dataclass
class Verdict:
    state: str          # free | slowdown | approach | stop | no_data
    scale: float        # factor applied to (v, omega)
    v: float
    omega: float
    time_to_collision: float = float("inf")   # [s] along the command, inf if none within the horizon


@dataclass
class ScanUpdate:
    accepted: bool        # False: a blind scan (too many NaN beams), nothing was refreshed
    nan_fraction: float   # fraction of NaN beams in the scan
    remembered: int       # near points kept from earlier scans (unseen by this one)


MEMORY_CELL = 0.02        # near-memory points are merged on a grid this fine [m]
MEMORY_BEARING_TOLERANCE = 0.05   # [rad] neighbouring beams that must all see a point to drop it
MEMORY_RANGE_TOLERANCE = 0.05     # [m] a reading this much short of a point occludes it (kept)
MEMORY_SEEN_FRACTION = 0.75       # share of those beams that must see a point to drop it


SEEN_CELL = 0.05          # seen-floor grid cell [m]
SEEN_HALF = 4.0           # the seen-floor grid spans this far round its centre [m]
SEEN_RECENTRE = 1.5       # re-centred on the robot when it is this far from the centre [m]
SEEN_SHORT = 0.05         # a ray counts as free this far short of its reading [m]
SEEN_REACH = 3.0          # ... and at most this far from the laser [m]
OUTLINE_STEP = 0.05       # footprint outline sampled this finely for the seen-floor check [m]


class SeenFloor:
    """Last time [s] each cell of an odometry-frame grid round the robot was seen free."""

    def __init__(self) -> None:
        n = int(round(2 * SEEN_HALF / SEEN_CELL))
        self.time = np.full((n, n), -np.inf)
        self.info = None

    def _centre(self, x: float, y: float) -> None:
        n = self.time.shape[0]
        if self.info is not None:
            cx = self.info.origin_x + SEEN_HALF
            cy = self.info.origin_y + SEEN_HALF
            if abs(x - cx) <= SEEN_RECENTRE and abs(y - cy) <= SEEN_RECENTRE:
                return
        ox = SEEN_CELL * np.floor((x - SEEN_HALF) / SEEN_CELL)
        oy = SEEN_CELL * np.floor((y - SEEN_HALF) / SEEN_CELL)
        if self.info is not None:   # keep the overlap (costmap_2d's rolling window shift)
            self.time = shift_grid(self.time, int(round((ox - self.info.origin_x) / SEEN_CELL)),
                                   int(round((oy - self.info.origin_y) / SEEN_CELL)), -np.inf)
        self.info = GridInfo(SEEN_CELL, n, n, ox, oy)

    def centre(self, x: float, y: float) -> None:
        """Keep the grid round (x, y): re-centred once that is SEEN_RECENTRE off its centre."""
        self._centre(float(x), float(y))

    def mark_rays(self, x0, y0, x1: np.ndarray, y1: np.ndarray, stamp: float, fan=None) -> None:
        """Cells crossed by the segments (x0, y0) -> (x1, y1) seen free at ``stamp``; with ``fan``
        (``costmap.obstacle.scan_fan``, from (x0, y0)) only those whose centre is inside it."""
        if self.info is None:
            self.centre(np.ravel(x0)[0], np.ravel(y0)[0])
        cols, rows, _ = trace_rays(self.info, x0, y0, x1, y1)
        if fan is not None and cols.size:
            inside = in_fan(self.info, rows, cols, (float(np.ravel(x0)[0]), float(np.ravel(y0)[0])), fan)
            cols, rows = cols[inside], rows[inside]
        self.time[rows, cols] = stamp

    def mark_polygon(self, polygon: np.ndarray, stamp: float) -> None:
        """The cells a world polygon covers (the floor under the footprint) seen free at ``stamp``."""
        if self.info is None:
            self.centre(*np.asarray(polygon, dtype=float).mean(axis=0))
        cols, rows = polygon_cells(self.info, polygon)
        self.time[rows, cols] = stamp

    def seen(self, x: np.ndarray, y: np.ndarray, since: float) -> np.ndarray:
        if self.info is None:
            return np.zeros(np.shape(x), dtype=bool)
        c, r = self.info.world_to_cell(x, y)
        ok = self.info.in_bounds(c, r)
        out = np.zeros(np.shape(x), dtype=bool)
        out[ok] = self.time[r[ok], c[ok]] >= since
        return out


class CollisionMonitor:
    """``update_scan`` (or ``update_points``) with each scan, ``check`` each command."""

    def __init__(self, config: CollisionMonitorConfig = CollisionMonitorConfig()) -> None:
        self.config = config
        self.footprint = np.asarray(config.footprint, dtype=float)
        self.stop_zone = pad_polygon(self.footprint, config.stop_margin)
        self.slowdown_zone = pad_polygon(self.footprint, config.slowdown_margin)
        self.points = np.zeros((0, 2))
        self.points_time: float | None = None
        self.memory = np.zeros((0, 4))      # near points (x, y, z, time last in view) in the odometry frame
        self.blind_time: float | None = None   # time of the last blind scan
        self.seen_floor = SeenFloor()
        self.base_in_odom = None             # (x, y, yaw) at the latest accepted scan (seen floor)
        self._outline = outline_points(self.footprint, OUTLINE_STEP)
        # the floor under the footprint, half a cell wider (the outline must not fall between cells)
        self._floor_footprint = pad_polygon(self.footprint, SEEN_CELL / 2)
        steps = int(np.ceil(config.time_before_collision / config.simulation_time_step - 1e-9))
        self._times = config.simulation_time_step * np.arange(1, steps + 1)

    def update_points(self, points: np.ndarray, stamp: float) -> None:
        """Obstacle points (N, 2) [m] in the base frame, measured at ``stamp`` [s]; non-finite rows dropped."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.points = points[np.isfinite(points).all(axis=1)]
        self.points_time = stamp

    def update_scan(self, ranges: np.ndarray, angle_min: float, angle_increment: float, range_min: float,
                    range_max: float, laser_to_base: np.ndarray, base_in_odom, stamp: float) -> ScanUpdate:
        """A LaserScan: ``laser_to_base`` the 4x4 pose of the laser in the base frame,
        ``base_in_odom`` (x, y, yaw) of the base in the odometry frame at the scan (None: unknown,
        the near memory is dropped), ``stamp`` [s] the time the scan counts for."""
        cfg = self.config
        ranges = np.asarray(ranges, dtype=float).ravel()
        nan_fraction = float(np.isnan(ranges).mean()) if ranges.size else 1.0
        if ranges.size == 0 or nan_fraction > cfg.max_nan_fraction:
            self.blind_time = stamp
            return ScanUpdate(False, nan_fraction, 0)
        laser_to_base = np.asarray(laser_to_base, dtype=float)
        local = scan_to_points(ranges, angle_min, angle_increment, range_min, range_max)
        base = (np.column_stack([local, np.zeros(len(local)), np.ones(len(local))]) @ laser_to_base.T)[:, :3]
        if not cfg.blind_reverse:
            self._see_floor(ranges, angle_min, angle_increment, range_min, range_max, laser_to_base,
                            base_in_odom, stamp)
        if cfg.near_memory_range <= 0 or base_in_odom is None:
            self.memory = np.zeros((0, 4))
            self.update_points(base[:, :2], stamp)
            return ScanUpdate(True, nan_fraction, 0)
        ox, oy, oyaw = (float(v) for v in base_in_odom)
        c, s = np.cos(oyaw), np.sin(oyaw)
        # the remembered points, now in the base and laser frames
        dx, dy = self.memory[:, 0] - ox, self.memory[:, 1] - oy
        mem_base = np.column_stack([c * dx + s * dy, -s * dx + c * dy, self.memory[:, 2]])
        # base -> laser: the rigid inverse (R^T, -R^T t); np.linalg.inv of a 4x4 was a tenth of
        # this node's CPU (py-spy, simulator)
        rot, trans = laser_to_base[:3, :3], laser_to_base[:3, 3]
        mem_laser = (mem_base - trans) @ rot
        beam = np.rint((np.arctan2(mem_laser[:, 1], mem_laser[:, 0]) - angle_min) / angle_increment)
        in_view = (beam >= 0) & (beam < ranges.size)
        # seen (again, or through) when most beams within MEMORY_BEARING_TOLERANCE read at or
        # beyond the point: pose errors between scans must not erode an obstacle from its edges,
        # and the odd empty bin of a depth-image scan (NaN) must not keep a point for ever
        k = int(np.ceil(MEMORY_BEARING_TOLERANCE / max(abs(angle_increment), 1e-6)))
        r = ranges[np.clip(beam[:, None] + np.arange(-k, k + 1), 0, ranges.size - 1).astype(int)]
        dist = np.hypot(mem_laser[:, 0], mem_laser[:, 1])[:, None]
        through = (r == np.inf) | (np.isfinite(r) & (r >= range_min) & (r >= dist - MEMORY_RANGE_TOLERANCE))
        seen = in_view & (through.mean(axis=1) >= MEMORY_SEEN_FRACTION)
        fresh = in_view | (stamp - self.memory[:, 3] <= cfg.near_memory_time)
        keep = ~seen & fresh & (np.hypot(mem_base[:, 0], mem_base[:, 1]) <= cfg.near_memory_range)
        kept = np.column_stack([mem_base[keep], np.where(in_view, stamp, self.memory[:, 3])[keep]])
        near = base[np.hypot(base[:, 0], base[:, 1]) <= cfg.near_memory_range]
        both = np.vstack([kept, np.column_stack([near, np.full(len(near), float(stamp))])])
        if len(both):      # merge duplicates on a fine grid
            _, first = np.unique(np.floor(both[:, :2] / MEMORY_CELL).astype(np.int64), axis=0, return_index=True)
            both = both[np.sort(first)]
        self.memory = np.column_stack([ox + c * both[:, 0] - s * both[:, 1],
                                       oy + s * both[:, 0] + c * both[:, 1], both[:, 2], both[:, 3]])
        self.update_points(np.vstack([base[:, :2], kept[:, :2]]), stamp)
        return ScanUpdate(True, nan_fraction, int(len(kept)))

    def _see_floor(self, ranges, angle_min, angle_increment, range_min, range_max, laser_to_base,
                   base_in_odom, stamp) -> None:
        """Mark the floor this scan saw free, and the floor under the footprint (seen floor)."""
        if base_in_odom is None:
            self.base_in_odom = None
            return
        ox, oy, oyaw = (float(v) for v in base_in_odom)
        self.base_in_odom = (ox, oy, oyaw)
        self.seen_floor.centre(ox, oy)
        c, s = np.cos(oyaw), np.sin(oyaw)
        n = ranges.size
        lb = np.asarray(laser_to_base, dtype=float)
        base_odom = np.array([[c, -s, 0.0, ox], [s, c, 0.0, oy], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        laser_odom = base_odom @ lb
        fan = scan_fan(laser_odom, angle_min, angle_min + angle_increment * max(n - 1, 0), angle_increment)
        # beams no further apart at SEEN_REACH than a cell (every other Kinect beam)
        stride = max(1, int(SEEN_CELL / max(abs(angle_increment) * SEEN_REACH, 1e-9)))
        angles = (angle_min + angle_increment * np.arange(n))[::stride]
        # what each beam saw, by the costmap's rule (NaN: nothing), SEEN_SHORT short, within SEEN_REACH
        reach = np.minimum(beam_reach(ranges, range_min, range_max, self.config.inf_is_valid)[::stride]
                           - SEEN_SHORT, SEEN_REACH)
        ok = np.isfinite(reach) & (reach > 0.0)
        if ok.any():
            ca, sa = np.cos(angles[ok]), np.sin(angles[ok])
            ones = np.ones(int(ok.sum()))
            ends = np.column_stack([reach[ok] * ca, reach[ok] * sa, 0 * ones, ones]) @ laser_odom.T
            self.seen_floor.mark_rays(laser_odom[0, 3], laser_odom[1, 3], ends[:, 0], ends[:, 1], stamp, fan)
        self.seen_floor.mark_polygon(place(self._floor_footprint, ox, oy, oyaw), stamp)

    def reverse_is_blind(self, v: float, omega: float, now: float) -> bool:
        """True when backing up at (v < 0, omega) moves the footprint's outline, within
        ``time_before_collision``, onto floor not seen free for ``near_memory_time`` (seen floor)."""
        cfg = self.config
        if cfg.blind_reverse or v >= 0.0:
            return False
        if self.base_in_odom is None:
            return True
        ox, oy, oyaw = self.base_in_odom
        times = self._times if self._times.size else np.array([cfg.simulation_time_step])
        x, y, yaw = integrate_arc(ox, oy, oyaw, v * times, omega * times)
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        px = np.asarray(x)[:, None] + c * self._outline[None, :, 0] - s * self._outline[None, :, 1]
        py = np.asarray(y)[:, None] + s * self._outline[None, :, 0] + c * self._outline[None, :, 1]
        return not self.seen_floor.seen(px, py, now - cfg.near_memory_time).all()

    def _points_in_moved(self, v: float, omega: float, times: np.ndarray, polygon: np.ndarray) -> np.ndarray:
        """(T, N) mask: point n inside ``polygon`` carried by the robot after times[t] of (v, omega)."""
        x, y, yaw = integrate_arc(0.0, 0.0, 0.0, v * times, omega * times)
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        dx = self.points[None, :, 0] - np.asarray(x)[:, None]
        dy = self.points[None, :, 1] - np.asarray(y)[:, None]
        local = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)
        return points_in_polygon(local, polygon)

    def time_to_collision(self, v: float, omega: float) -> float:
        """Seconds until the footprint moving at (v, omega) touches a point; inf beyond the horizon."""
        if self._times.size == 0 or self.points.shape[0] == 0 or (v == 0 and omega == 0):
            return float("inf")
        hits = self._points_in_moved(v, omega, self._times, self.footprint).sum(axis=1) >= self.config.min_points
        first = np.flatnonzero(hits)
        return float(self._times[first[0]]) if first.size else float("inf")

    def _moving_away(self, v: float, omega: float, inside: np.ndarray) -> bool:
        if v == 0 and omega == 0:
            return False
        pts = self.points[inside]
        before = distance_to_polygon(pts, self.footprint).min()
        x, y, yaw = integrate_arc(0.0, 0.0, 0.0, v * self.config.simulation_time_step,
                                  omega * self.config.simulation_time_step)
        c, s = np.cos(yaw), np.sin(yaw)
        d = pts - np.array([x, y])
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
        return distance_to_polygon(local, self.footprint).min() > before + 1e-6

    def check(self, v: float, omega: float, now: float) -> Verdict:
        """The command (v [m/s], omega [rad/s]) that may be sent at time ``now`` [s], and why."""
        if not (np.isfinite(v) and np.isfinite(omega)):
            return Verdict(STOP, 0.0, 0.0, 0.0)
        if self.reverse_is_blind(v, omega, now):
            turn = self._check(0.0, omega, now)
            return Verdict(BLIND_REVERSE, turn.scale, 0.0, turn.omega, turn.time_to_collision)
        return self._check(v, omega, now)

    def _check(self, v: float, omega: float, now: float) -> Verdict:
        cfg = self.config
        if self.points_time is None or now - self.points_time > cfg.source_timeout:
            if self.blind_time is not None and now - self.blind_time <= cfg.source_timeout:
                # the scan arrives but sees nothing (e.g. an obstacle inside the Kinect's dead zone
                # fills the view): no forward motion; turning on the spot or backing away is no
                # less safe than this forward-looking sensor ever made it, and lets the robot out.
                # A forward arc keeps its turn (the planner's way round, which a local planner
                # facing a standing robot keeps asking for), without the forward part.
                return Verdict(NO_DATA, 1.0 if v <= 0.0 else 0.0, min(v, 0.0), omega)
            return Verdict(NO_DATA, 0.0, 0.0, 0.0)
        if self.points.shape[0] == 0:
            return Verdict(FREE, 1.0, v, omega)
        # the robot has moved on this command since the points were measured
        ttc = max(0.0, self.time_to_collision(v, omega) - max(0.0, now - self.points_time))
        in_stop = points_in_polygon(self.points, self.stop_zone)
        if in_stop.sum() >= cfg.min_points and not (ttc == float("inf") and self._moving_away(v, omega, in_stop)):
            return Verdict(STOP, 0.0, 0.0, 0.0, ttc)
        state, scale = FREE, 1.0
        if points_in_polygon(self.points, self.slowdown_zone).sum() >= cfg.min_points:
            state, scale = SLOWDOWN, cfg.slowdown_ratio
        if ttc < float("inf"):
            approach = 0.0 if ttc <= cfg.simulation_time_step else ttc / cfg.time_before_collision
            if approach < scale:
                state, scale = (STOP if approach == 0.0 else APPROACH), approach
        return Verdict(state, scale, v * scale, omega * scale, ttc)


def scan_to_points(ranges: np.ndarray, angle_min: float, angle_increment: float, range_min: float,
                   range_max: float) -> np.ndarray:
    """(N, 2) points [m] in the laser frame of the valid beams (finite, within [range_min, range_max])."""
    ranges = np.asarray(ranges, dtype=float)
    angles = angle_min + angle_increment * np.arange(ranges.size)
    valid = np.isfinite(ranges) & (ranges >= range_min) & (ranges <= range_max)
    r, a = ranges[valid], angles[valid]
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
