"""Global localisation without a pose, as a state machine (no rospy): turn, search, decide, drive.

:class:`AutoLocalizer` localises a robot that knows its map but not where it is in it:

1. **turn** a full turn on the spot at ``turn_rate``, keeping a scan every ``scan_period`` s;
2. **search**: stitch every scan kept so far (the turns and the legs between them) into one point
   set in the frame of the robot's latest odometry pose (:func:`.global_search.stitch_scans`) and
   score it against the map's likelihood field over every free cell and heading
   (:class:`.global_search.GlobalSearch`, branch and bound): ranked, distinct candidate places;
3. **decide** (:func:`decide`): accept the best place only when it is *clearly ahead of the best
   other place* — its score at least ``min_score`` and the runner-up's below ``accept_ratio`` of
   it. Never on its own fit alone: a look-alike place can fit a turn's scans as well as the true
   one (two identical rooms, a symmetric hall, a long corridor), and then only the margin tells;
4. otherwise **drive towards a place that tells the candidates apart** (:meth:`AutoLocalizer.plan_route`).
   The plausible hypotheses (candidates scoring at least ``plausible`` of the best, at most
   ``plan_hypotheses``, none that puts the robot within ``plan_clearance`` of a wall) all agree
   on how the robot moves relative to where it is now, so the planner works on a grid in the
   robot's frame: a cell is open when it is ``half_width + plan_margin`` clear of the map's walls
   under *every* hypothesis. Over the cells reachable through open cells (Dijkstra, within
   ``plan_range``) it predicts each hypothesis's 360 deg view (ray casts on the map, precomputed
   once per map on a ``view_lattice`` grid) and counts for each pair the readings whose ranges
   differ clearly; the goal is the nearest place (geodesic) where the worst pair differs
   (nearly) the most, and the route is that path cut into straight segments on open cells.
   Legs of at most ``leg`` follow it; after each leg the localiser searches again (the camera
   looked ahead while driving) and re-plans from the new candidates, without turning. It turns a
   full turn again only at the goal (to see the view that differs), or where the next leg was
   not seen free. A leg must be safe three ways (:meth:`AutoLocalizer.safe_length`): its
   corridor (``half_width``) clear of every reading since the latest turn began up to
   ``route_front`` short of the nearest, its centre line on space those scans saw through
   (NaN saw nothing), and free in the map under every plausible hypothesis; before and while
   driving, the live view ahead must confirm it (:meth:`AutoLocalizer.ahead_clear`: a view that
   reads almost only NaN / -Inf counts as something too near, so a route leg turns up to 45 deg
   off the route where the map predicts the camera would look beyond its far limit,
   ``blind_range``). Legs only go forwards. Where no place within reach tells the hypotheses
   apart (a symmetric room), it falls back to the leg the last turn saw free where the
   candidates' predicted views differ most, and turns again after it;
5. give up after ``timeout`` s (or ``max_legs`` legs) with a clear message naming the best two
   places and their scores, rather than accept a guess.

Candidates that put the robot's centre within ``min_clearance`` of a non-free cell (its body
would be in a wall: a fit slid into a corner) are dropped before the decision.

The result is ``map_odom``: the map -> odom transform of the accepted place (the candidate's pose
composed with the inverse of the odometry pose it refers to), and ``covariance`` (x, y, yaw) for
amcl's ``initialpose``. Poses are (x, y, yaw); odometry poses are odom -> base; scans are (beam
headings in the base frame [rad], ranges [m]) with NaN = no reading, +Inf = nothing within range,
-Inf = something too near (depthimage_to_laserscan's ``use_inf``).

The same object runs in the ``auto_localizer`` node (ROS time) and in the offline battery
(:mod:`.battery`, simulated time): ``start(t)``, ``add_odom(t, pose)``, ``add_scan(t, pose,
headings, ranges)``, ``command(t) -> (v, w)``, ``status`` / ``message`` / ``map_odom``.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import List, Optional, Sequence, Tuple

import numpy as np
from scipy.ndimage import binary_dilation
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from diffbot_base.kinematics import wrap_angle

from ..evaluation import compose, invert
from ..grid import GridInfo, distance_field, raycast, trace_rays
from ..mapio import OccupancyMap
from .candidates import Candidate
from .global_search import GlobalSearch
from .scan_stitching import stitch_scans

RUNNING, LOCALIZED, FAILED = "running", "localized", "failed"
_VIEWS: "OrderedDict" = OrderedDict()        # the maps' predicted views (see AutoLocalizer._map_views)
TURN, FACE, DRIVE, SEARCH = "turn", "face", "drive", "search"


@dataclass(frozen=True)
class AutoLocalizerConfig:
    """Parameters (the node's private parameters of the same names)."""

    turn_rate: float = 0.4            # [rad/s] the turns on the spot
    speed: float = 0.15               # [m/s] the legs
    leg: float = 1.0                  # [m] longest leg
    min_leg: float = 0.3              # [m] shorter free space than this is no leg
    min_front: float = 0.6            # [m] a leg ends this far short of the nearest reading ahead
    half_width: float = 0.225         # [m] half the corridor a leg needs (robot 0.125 + margin)
    timeout: float = 90.0             # [s] give up after this long
    max_legs: int = 40                # ... or after this many legs
    accept_ratio: float = 0.95        # the runner-up must score below this share of the best ...
    min_margin: float = 20.0          # ... and the best explain this many readings more than it
    min_score: float = 0.5            # the best must score at least this (mean likelihood 0..1)
    min_points: int = 50              # fewer stitched readings than this: nothing to search with
    max_range: float = 4.0            # [m] readings used (the Kinect's useful range)
    scan_period: float = 0.25         # [s] keep a scan this often
    voxel: float = 0.05               # [m] thinning of the stitched points
    sigma: float = 0.1                # [m] likelihood field exp(-d^2 / 2 sigma^2)
    max_dist: float = 0.5             # [m] ... zero beyond
    min_separation: float = 1.0       # [m] two candidates closer than this (and than ...)
    min_angle_separation: float = math.radians(45.0)   # ... this in heading) are one place
    max_candidates: int = 8
    plausible: float = 0.8            # candidates scoring this share of the best steer the legs
    search_candidates: int = 24       # candidates the search returns for re-scoring
    min_clearance: float = 0.1        # [m] a candidate this near a wall has the robot's body in it
    plan_clearance: float = 0.15      # [m] a candidate this near a wall does not steer the legs
    free_weight: float = 1.0          # a ray through a wall costs as much as an endpoint on one gains
    free_spacing: float = 0.3         # [m] samples along each ray for the free-space check ...
    free_margin: float = 0.3          # [m] ... up to this short of its reading
    heading_bins: int = 36            # leg headings considered (every 10 deg)
    view_beams: int = 72              # beams of a predicted 360 deg view
    plan_hypotheses: int = 8          # plausible candidates a route must serve (free under all)
    plan_range: float = 10.0          # [m] farthest route (geodesic) considered
    plan_resolution: float = 0.1      # [m] cells of the route planner's grid (robot frame)
    plan_margin: float = 0.1          # [m] a route keeps half_width + this from the map's walls
    view_lattice: float = 0.1         # [m] spacing of the map's precomputed 360 deg views
    view_tolerance: float = 0.3       # [m] two predicted beams differing more than this differ
    view_readings: float = 40.0       # predicted readings telling every pair apart: "clearly"
    min_view_readings: float = 8.0    # a best place below this tells nothing: no route
    arrive_tolerance: float = 0.3     # [m] a route's goal this near is reached
    blind_range: float = 4.9          # [m] the depth camera reads nothing (NaN) beyond about this
    route_front: float = 0.3          # [m] a route's leg keeps this to a reading ahead (its bends
                                      # are planned clear of the map's walls; min_front is for legs
                                      # chosen from the turn alone)

    def __post_init__(self) -> None:
        positive = ("turn_rate", "speed", "leg", "min_leg", "half_width", "timeout", "accept_ratio", "min_margin",
                    "min_score", "max_range", "scan_period", "voxel", "sigma", "max_dist",
                    "min_separation", "min_angle_separation")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"parameter '{name}' must be > 0, got {value!r}")
        if not self.accept_ratio < 1.0:
            raise ValueError(f"parameter 'accept_ratio' must be < 1, got {self.accept_ratio!r}")
        if not self.min_front >= 0:
            raise ValueError(f"parameter 'min_front' must be >= 0, got {self.min_front!r}")
        for name in ("max_legs", "min_points", "max_candidates", "heading_bins", "view_beams"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 0:
                raise ValueError(f"parameter '{name}' must be a whole number >= 0, got {getattr(self, name)!r}")
        if not (self.free_weight >= 0 and self.free_spacing > 0 and self.free_margin >= 0):
            raise ValueError("free_weight and free_margin must be >= 0, free_spacing > 0")
        if self.heading_bins < 4 or self.view_beams < 8 or self.max_candidates < 2:
            raise ValueError("heading_bins >= 4, view_beams >= 8 and max_candidates >= 2 are needed")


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


def free_samples(scans, reference, max_range: float, spacing: float, margin: float,
                 voxel: float = 0.1) -> np.ndarray:
    """Points the scans saw through, (N, 2) in the frame of ``reference``: every ``spacing`` along
    each ray from ``spacing`` up to ``margin`` short of its reading (+Inf: of ``max_range``; NaN
    and -Inf rays saw nothing). At the true place none of them lies in a wall."""
    pseudo = []
    for pose, headings, ranges in scans:
        r = np.asarray(ranges, dtype=float)
        h = np.asarray(headings, dtype=float)
        reach = np.where(r == np.inf, max_range, np.where(np.isfinite(r), np.minimum(r, max_range), 0.0)) - margin
        for d in np.arange(spacing, max_range, spacing):
            sel = reach >= d
            if sel.any():
                pseudo.append((pose, h[sel], np.full(int(sel.sum()), d)))
    return stitch_scans(pseudo, reference, voxel=voxel) if pseudo else np.zeros((0, 2))


class AutoLocalizer:
    """The turn / search / leg state machine; see the module docstring."""

    def __init__(self, occupancy_map: OccupancyMap, config: AutoLocalizerConfig = AutoLocalizerConfig(),
                 search: Optional[GlobalSearch] = None) -> None:
        self.config = config
        self.map = occupancy_map
        self.search = search if search is not None else GlobalSearch(
            occupancy_map.occupied, occupancy_map.free, occupancy_map.info, sigma=config.sigma,
            max_dist=config.max_dist)
        self._blocking = ~occupancy_map.free        # what a predicted view stops at
        self._clearance_grid = None                 # distance to the nearest non-free cell [m]
        self._wall_depth = None                     # in occupied cells: distance to the nearest free one
        self.status = RUNNING
        self.message = "not started"
        self.map_odom: Optional[Tuple[float, float, float]] = None
        self.covariance: Optional[np.ndarray] = None
        self.candidates: List[Candidate] = []      # latest search, best first (robot at reference)
        self.reference: Optional[Tuple[float, float, float]] = None   # odom pose they refer to
        self.searches = 0
        self.legs = 0
        self.log: List[str] = []                   # progress, for rosout / the battery
        self.history: List[dict] = []              # every search: t, reference, points, candidates, decision
        self._scans: list = []                     # (t, odom pose, headings, ranges)
        self._turn_scans: list = []                # the latest turn's, for the free-space check
        self._look_scans: list = []                # since the latest turn began (its legs too)
        self._turn_place: Optional[Tuple[float, float]] = None   # odom (x, y) of the latest turn
        self._route: List[Tuple[float, float]] = []   # odom waypoints towards the planned view
        self._goal: Optional[Tuple[float, float]] = None        # the route's end (odom)
        self._odom: Optional[Tuple[float, float, float]] = None
        self._mount = (0.0, 0.0, 0.0)             # the scan's origin in the base frame
        self._latest = None                        # the latest scan (base-frame headings, ranges)
        self._t0: Optional[float] = None
        self._now = 0.0
        self._phase = TURN
        self._turned = 0.0
        self._last_yaw: Optional[float] = None
        self._target: Optional[Tuple[float, float]] = None   # leg (heading in odom, length)
        self._front = config.min_front             # the leg's distance kept to a reading ahead
        self._leg_start: Optional[Tuple[float, float, float]] = None

    # inputs --------------------------------------------------------------------------------
    def start(self, t: float) -> None:
        self._t0 = float(t)
        self.status, self.message = RUNNING, "turning"
        self._start_turn()
        self._say(f"localising: turning a full turn at {self.config.turn_rate:.2f} rad/s")

    def set_sensor_mount(self, mount: Sequence[float]) -> None:
        """Where the beams start in the base frame (x, y [m]; the headings given to add_scan are
        already in the base frame, so a yaw here is ignored). A Kinect 0.1 m ahead of the base
        otherwise puts every endpoint 0.1 m off."""
        self._mount = (float(mount[0]), float(mount[1]), 0.0)

    def add_odom(self, t: float, pose: Sequence[float]) -> None:
        self._odom = (float(pose[0]), float(pose[1]), float(pose[2]))

    def add_scan(self, t: float, odom_pose: Sequence[float], headings, ranges) -> None:
        if self.status != RUNNING or self._t0 is None:
            return
        h, r = np.asarray(headings, dtype=float), np.asarray(ranges, dtype=float)
        self._latest = (h, r)                      # every scan: the live check ahead of a leg
        if self._scans and t - self._scans[-1][0] < self.config.scan_period:
            return
        origin = tuple(float(v) for v in compose(odom_pose[:3], self._mount))   # the beams' origin in odom
        row = (float(t), origin, h, r)
        self._scans.append(row)
        if self._phase == TURN:
            self._turn_scans.append(row)
        self._look_scans.append(row)

    # the state machine -----------------------------------------------------------------------
    def command(self, t: float) -> Tuple[float, float]:
        """(v [m/s], w [rad/s]) for now; (0, 0) once done or while nothing is known."""
        if self.status != RUNNING or self._t0 is None or self._odom is None:
            return 0.0, 0.0
        cfg = self.config
        if self.expire(t):
            return 0.0, 0.0
        self._now = float(t)
        x, y, yaw = self._odom
        if self._last_yaw is not None:
            self._turned += abs(float(wrap_angle(yaw - self._last_yaw)))
        self._last_yaw = yaw
        if self._phase == TURN:
            if self._turned < 2.0 * math.pi:
                return 0.0, cfg.turn_rate
            self._turn_place = (x, y)
            if not self._next_move(turned=True):
                return 0.0, 0.0 if self.status != RUNNING else cfg.turn_rate
        elif self._phase == SEARCH:
            if not self._next_move(turned=False):
                return 0.0, 0.0 if self.status != RUNNING else cfg.turn_rate
        if self._phase == FACE:
            err = float(wrap_angle(self._target[0] - yaw))
            if abs(err) > 0.05:
                return 0.0, math.copysign(min(cfg.turn_rate, max(0.1, 1.5 * abs(err))), err)
            if self.ahead_clear(self._target[1], self._front) < min(cfg.min_leg, self._target[1]):
                # the live view along the leg disagrees with the turn (too near to see, or in the
                # way): no leg this way; look again
                self._say("localising: the view ahead is not clear for the leg; turning again")
                self._start_turn()
                return 0.0, 0.0
            self._phase = DRIVE
            self._leg_start = (x, y, t)
        x0, y0, t_start = self._leg_start
        driven = math.hypot(x - x0, y - y0)
        blocked = self.ahead_clear(self._target[1] - driven, self._front) < min(cfg.min_leg, self._target[1] - driven)
        if driven >= self._target[1] or blocked or t - t_start > self._target[1] / cfg.speed + 10.0:
            self.legs += 1
            self._say(f"localising: leg {self.legs} driven ({driven:.2f} m{', stopped: something ahead' if blocked else ''}); "
                      "searching again")
            self._phase = SEARCH                   # stand still for one step, then search
            return 0.0, 0.0
        err = float(wrap_angle(self._target[0] - yaw))
        return cfg.speed, max(-cfg.turn_rate, min(cfg.turn_rate, err))

    def ahead_clear(self, length: float, front: Optional[float] = None) -> float:
        """How far [m] the latest scan shows the robot's corridor (``half_width``) free straight
        ahead, keeping ``front`` (default ``min_front``) to a reading, capped at ``length``; 0 when the middle of the
        view reads mostly NaN or -Inf (too near to measure: never drive into what is not seen)."""
        cfg = self.config
        if self._latest is None:
            return 0.0
        h, r = self._latest
        middle = np.abs(h) <= math.radians(15.0)
        if not middle.any():
            return 0.0                              # the sensor does not look ahead
        # NaN is "no reading": too near (< range_min) or too far for the camera; a view ahead that
        # reads almost nothing is taken as something too near to measure
        unseen = np.isnan(r[middle]) | (r[middle] == -np.inf)
        if unseen.mean() > 0.9:
            return 0.0
        ok = np.isfinite(r)
        along = self._mount[0] + r[ok] * np.cos(h[ok])
        across = self._mount[1] + r[ok] * np.sin(h[ok])
        ahead = (along > 0.0) & (np.abs(across) <= cfg.half_width)
        front = cfg.min_front if front is None else front
        free = float(along[ahead].min()) - front if ahead.any() else cfg.max_range - front
        return max(0.0, min(length, free))

    def expire(self, t: float) -> bool:
        """Give up (status failed, the reason in ``message``) once ``timeout`` has passed; True
        then. The node calls it also while its inputs are stale and it does not drive."""
        if self.status == RUNNING and self._t0 is not None and t - self._t0 > self.config.timeout:
            self._fail(f"gave up after {t - self._t0:.0f} s: {self.message}")
        return self.status == FAILED

    def pose_in_map(self, odom_pose: Sequence[float]):
        """The robot's pose in the map at ``odom_pose`` once localised, else None."""
        if self.map_odom is None:
            return None
        return tuple(float(v) for v in compose(self.map_odom, odom_pose))

    # steps -----------------------------------------------------------------------------------
    def _search_and_decide(self) -> None:
        cfg = self.config
        self.reference = self._odom
        scans = [(p, h, r) for _, p, h, r in self._scans]
        points = stitch_scans(scans, self.reference, voxel=cfg.voxel, max_range=cfg.max_range)
        self.searches += 1
        if len(points) < cfg.min_points:
            self.candidates = []
            self.message = f"only {len(points)} readings in the turns so far (< {cfg.min_points}): nothing to localise with"
            self._say("localising: " + self.message)
            return
        found = self.search.search(points, max_candidates=max(cfg.search_candidates, cfg.max_candidates),
                                   min_separation=cfg.min_separation,
                                   min_angle_separation=cfg.min_angle_separation)
        self.candidates = self._rescore(found, points, scans)[:cfg.max_candidates]
        stats = getattr(self.search, "last_stats", None) or {}
        unseen = 0.0 if stats.get("complete", True) else float(stats.get("threshold", 0.0))
        decision = decide(self.candidates, len(points), cfg.accept_ratio, cfg.min_margin, cfg.min_score, unseen)
        self.history.append(dict(t=self._now, reference=self.reference, points=len(points), accept=decision.accept,
                                 ratio=decision.ratio, margin=decision.margin,
                                 candidates=[(c.x, c.y, c.yaw, c.score) for c in self.candidates]))
        self.message = decision.reason
        self._say(f"localising: search {self.searches} over {len(points)} points, "
                  f"{len(self.candidates)} candidates: {decision.reason}")
        if decision.accept:
            best = self.candidates[0]
            self.map_odom = tuple(float(v) for v in compose((best.x, best.y, best.yaw), invert(self.reference)))
            self.covariance = np.array(best.covariance, dtype=float)
            self.status = LOCALIZED
            self.message = "localised: " + decision.reason

    def _rescore(self, found: List[Candidate], points: np.ndarray, scans) -> List[Candidate]:
        """The search's candidates without those where the robot's body would overlap a wall
        (closer than ``min_clearance`` to a non-free cell), re-ranked with the free-space
        evidence: from each score, the
        share (per endpoint, times ``free_weight``) of the points the rays saw through that land
        inside a wall there (an occupied cell at least two cells from the nearest free one, so that
        rays grazing a wall at the true place, off by the search's half-cell steps, do not count)."""
        cfg = self.config
        if found:
            # no place where the robot's body (radius 0.125 m) would be inside a wall: the
            # distance between cell centres to the nearest non-free cell of the candidate's cell
            # at least min_clearance (the search's own error is ~ a cell)
            col, row = self.map.info.world_to_cell([c.x for c in found], [c.y for c in found])
            inside = self.map.info.in_bounds(col, row)
            room = np.zeros(len(found))
            room[inside] = self._clearance()[row[inside], col[inside]]
            found = [c for c, r in zip(found, room) if r >= cfg.min_clearance]
        if not found or cfg.free_weight == 0:
            return list(found)
        free = free_samples(scans, self.reference, cfg.max_range, cfg.free_spacing, cfg.free_margin)
        if not len(free):
            return list(found)
        poses = np.array([(c.x, c.y, c.yaw) for c in found])
        world = compose(poses[:, None, :], np.column_stack([free, np.zeros(len(free))])[None, :, :])
        col, row = self.map.info.world_to_cell(world[..., 0], world[..., 1])
        inside = self.map.info.in_bounds(col, row)
        if self._wall_depth is None:
            self._wall_depth = np.where(self.map.occupied, distance_field(self.map.free, self.map.info.resolution), 0.0)
        hits = np.zeros(col.shape, dtype=bool)
        hits[inside] = self._wall_depth[row[inside], col[inside]] >= 1.5 * self.map.info.resolution
        penalty = cfg.free_weight * hits.sum(axis=1) / len(points)
        out = [replace(c, score=float(c.score - p)) for c, p in zip(found, penalty)]
        return sorted(out, key=lambda c: -c.score)

    def _choose_leg(self) -> Optional[Tuple[float, float]]:
        """(heading in the odom frame, length) of the most telling leg the last turn saw free."""
        cfg = self.config
        x, y, yaw = self._odom
        turn_points = stitch_scans([(p, h, r) for _, p, h, r in self._turn_scans], self._odom, voxel=cfg.voxel,
                                   max_range=cfg.max_range)
        headings = (np.arange(cfg.heading_bins) + 0.5) * 2.0 * math.pi / cfg.heading_bins - math.pi
        seen = self._seen_headings(headings)
        too_near = self._too_near_points()
        blocking = np.vstack([turn_points, too_near]) if len(too_near) else turn_points
        free = free_leg_lengths(blocking, headings, seen, cfg.half_width, cfg.leg + cfg.min_front)
        free = np.minimum(free, self._map_free_lengths(headings, cfg.leg + cfg.min_front))
        length = np.minimum(cfg.leg, free - cfg.min_front)
        ok = length >= cfg.min_leg
        if not ok.any():
            return None
        utility = self._view_difference(headings, length) + 0.1 * length
        utility[~ok] = -np.inf
        i = int(np.argmax(utility))
        self._say(f"localising: leg of {length[i]:.2f} m at {math.degrees(wrap_angle(yaw + headings[i])):.0f} deg "
                  f"(odom) where the candidates' views differ most ({utility[i]:.2f})")
        return float(wrap_angle(yaw + headings[i])), float(length[i])

    def _map_free_lengths(self, headings: np.ndarray, max_length: float) -> np.ndarray:
        """Per heading: how far the map leaves the robot's corridor free, the shortest over the
        plausible candidates (:meth:`_hypotheses`): what the
        camera cannot see (too near, too dark) the map may still know, and under every place the
        robot may be at the leg must be free."""
        cfg = self.config
        if not self.candidates:
            return np.full(len(headings), max_length)
        clearance = self._clearance()
        steps = np.arange(0.0, max_length + 1e-9, 0.5 * self.map.info.resolution)
        out = np.full(len(headings), max_length)
        for (x, y, yaw), _ in self._hypotheses():
            a = yaw + headings[:, None]
            col, row = self.map.info.world_to_cell(x + steps[None, :] * np.cos(a), y + steps[None, :] * np.sin(a))
            inside = self.map.info.in_bounds(col, row)
            ok = np.zeros(col.shape, dtype=bool)
            ok[inside] = clearance[row[inside], col[inside]] > self._need(clearance, x, y, cfg.half_width, steps)[
                np.nonzero(inside)[1]]
            first_bad = np.where(ok.all(axis=1), len(steps), np.argmin(ok, axis=1))
            out = np.minimum(out, np.where(first_bad >= len(steps), max_length, steps[np.maximum(first_bad - 1, 0)]))
        return out

    def _need(self, clearance: np.ndarray, x: float, y: float, need: float, dist: np.ndarray) -> np.ndarray:
        """The clearance [m] a leg or route must keep at ``dist`` [m] from the robot at (x, y) under
        one hypothesis: ``need``, but within 0.5 m of the robot no more than the robot has there
        now less 2 cm (never below ``plan_clearance``), so that a hypothesis that puts the robot
        near a wall lets it drive away from the wall rather than forbid every move."""
        col, row = self.map.info.world_to_cell(x, y)
        now = float(clearance[row, col]) if self.map.info.in_bounds(col, row) else 0.0
        here = min(need, max(self.config.plan_clearance, now - 0.02))
        return np.where(np.asarray(dist) <= 0.5, here, need)

    def _plausible(self) -> List[Candidate]:
        """The top four candidates scoring at least ``plausible`` x the best."""
        if not self.candidates:
            return []
        best = self.candidates[0].score
        return [c for c in self.candidates[:4] if c.score >= self.config.plausible * best]

    def _clearance(self) -> np.ndarray:
        if self._clearance_grid is None:
            self._clearance_grid = distance_field(~self.map.free, self.map.info.resolution)
        return self._clearance_grid

    def _seen_headings(self, headings: np.ndarray) -> np.ndarray:
        """True for the headings (robot frame) the last turn had a reading (finite or +Inf) near."""
        x, y, yaw = self._odom
        hit = np.zeros(len(headings), dtype=bool)
        tol = math.pi / len(headings)
        for _, (px, py, pyaw), h, r in self._turn_scans:
            valid = ~np.isnan(r) & (r != -np.inf)
            if not valid.any():
                continue
            dirs = wrap_angle(pyaw + h[valid] - yaw)
            diff = np.abs(wrap_angle(headings[:, None] - dirs[None, :]))
            hit |= (diff <= tol).any(axis=1)
        return hit

    def _too_near_points(self, scans=None) -> np.ndarray:
        """-Inf readings of ``scans`` (default: the last turn's; something within range_min) as
        points at 0.3 m, in the frame of the latest odometry pose."""
        near = [(p, h[r == -np.inf], np.full(int((r == -np.inf).sum()), 0.3))
                for _, p, h, r in (self._turn_scans if scans is None else scans)]
        return stitch_scans(near, self._odom, voxel=None)

    def _view_difference(self, headings: np.ndarray, length: np.ndarray) -> np.ndarray:
        """Per leg heading: the score-weighted mean difference of the candidates' predicted 360 deg
        views [m] at the leg's end (0 with fewer than two candidates)."""
        cfg = self.config
        cands = self._plausible()
        if len(cands) < 2:
            return np.zeros(len(headings))
        rel = compose(invert(self.reference), self._odom)        # robot now, in the reference frame
        beams = np.linspace(-math.pi, math.pi, cfg.view_beams, endpoint=False)
        views = []
        for c in cands:
            now = compose((c.x, c.y, c.yaw), rel)
            ends = np.column_stack([now[0] + length * np.cos(now[2] + headings),
                                    now[1] + length * np.sin(now[2] + headings), now[2] + headings])
            views.append(raycast(self._blocking, self.map.info, ends[:, :1], ends[:, 1:2],
                                 ends[:, 2:3] + beams[None, :], cfg.max_range))
        out = np.zeros(len(headings))
        total = 0.0
        for i in range(len(cands)):
            for j in range(i + 1, len(cands)):
                w = cands[i].score * cands[j].score
                out += w * np.abs(views[i] - views[j]).mean(axis=1)
                total += w
        return out / max(total, 1e-9)

    def _next_move(self, turned: bool) -> bool:
        """After a full turn (``turned``) or a leg: search, decide and, while ambiguous, set the
        next leg (phase FACE, True). False when done (accepted / gave up) or a turn was begun."""
        cfg = self.config
        self._search_and_decide()
        if self.status != RUNNING:
            return False
        if self.legs >= cfg.max_legs:
            self._fail(f"gave up after {cfg.max_legs} legs: {self.message}")
            return False
        target = self._route_leg(turned)
        self._front = cfg.route_front if target is not None else cfg.min_front
        if target is None and turned:
            target = self._choose_leg()
            if target is None:
                self._say("localising: no free heading for a leg; turning again")
        if target is None:
            self._start_turn()
            return False
        self._target = target
        self._phase = FACE
        return True

    # routes towards a telling view -------------------------------------------------------------
    def _route_leg(self, turned: bool) -> Optional[Tuple[float, float]]:
        """(heading in odom, length) of the next leg along a planned route, or None: no route
        (nothing tells the candidates apart within reach), its goal reached, or its next leg not
        safe from here (then a full turn looks again; after one, the per-leg choice decides)."""
        cfg = self.config
        x, y, yaw = self._odom
        near_turn = (self._turn_place is not None
                     and math.hypot(x - self._turn_place[0], y - self._turn_place[1]) < cfg.arrive_tolerance)
        plan = self.plan_route()
        if plan is None:
            self._route, self._goal = [], None
            return None
        route, utility = plan
        self._goal = route[-1]
        if math.hypot(self._goal[0] - x, self._goal[1] - y) < cfg.arrive_tolerance:
            self._route = []
            if not near_turn:
                self._say("localising: at the place where the candidates' views differ most; turning to look")
            return None
        self._route = list(route)
        wx, wy = self._route[0]
        toward = math.atan2(wy - y, wx - x)
        want = min(cfg.leg, math.hypot(wx - x, wy - y))
        # the route's heading, or the nearest one within 45 deg of it that is safe and that the
        # camera will see along (a view ahead beyond its far limit reads NaN: taken as too near)
        length, heading = 0.0, toward
        for off in (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0, 45.0, -45.0):
            h = float(wrap_angle(toward + math.radians(off)))
            rel = float(wrap_angle(h - yaw))
            if self._blind_ahead(rel):
                continue
            length = self.safe_length(rel, want if off == 0.0 else min(want, cfg.leg * math.cos(math.radians(off))),
                                      cfg.route_front)
            if length >= min(cfg.min_leg, want):
                heading = h
                break
        else:
            length = 0.0
        if length < min(cfg.min_leg, want):
            self._say(f"localising: the route's next leg ({math.degrees(toward):.0f} deg odom) is not seen free"
                      + ("" if turned else "; turning to look"))
            return None
        self._say(f"localising: leg of {length:.2f} m at {math.degrees(heading):.0f} deg (odom) on a "
                  f"{self._route_length(route):.1f} m route to where the candidates' views differ "
                  f"({utility:.0f} readings)")
        return float(heading), float(length)

    def _blind_ahead(self, heading: float) -> bool:
        """True when, under some plausible hypothesis, the map predicts that the middle of the
        camera's view along ``heading`` (robot frame) lies beyond the camera's far limit
        (``blind_range``): the live check ahead would read NaN there and stop the leg."""
        cfg = self.config
        beams = np.radians(np.linspace(-15.0, 15.0, 7))
        for (hx, hy, hyaw), _ in self._hypotheses():
            r = raycast(self._blocking, self.map.info, hx, hy, hyaw + heading + beams, cfg.blind_range + 0.1)
            if np.mean(r > cfg.blind_range) > 0.85:
                return True
        return False

    def _route_length(self, route) -> float:
        pts = np.vstack([self._odom[:2], np.asarray(route)])
        return float(np.hypot(*np.diff(pts, axis=0).T).sum())

    def _hypotheses(self) -> List[Tuple[Tuple[float, float, float], float]]:
        """The plausible candidates as (the robot's pose now in the map, score): the candidates
        scoring at least ``plausible`` x the best, at most ``plan_hypotheses`` of them, leaving
        out those that put the robot now within ``plan_clearance`` of a wall (its body would
        touch it: a fit that slid into a corner; if kept, it would forbid every leg)."""
        if not self.candidates or self.reference is None:
            return []
        cfg = self.config
        rel = compose(invert(self.reference), self._odom)
        best = self.candidates[0].score
        clearance = self._clearance()
        out = []
        for c in self.candidates[:cfg.plan_hypotheses]:
            if c.score < cfg.plausible * best:
                continue
            now = tuple(float(v) for v in compose((c.x, c.y, c.yaw), rel))
            col, row = self.map.info.world_to_cell(now[0], now[1])
            if not (self.map.info.in_bounds(col, row) and clearance[row, col] >= cfg.plan_clearance):
                continue                # the robot's body would touch a wall there: not steering
            out.append((now, c.score))
        return out

    def plan_route(self):
        """Where to look from, and how to get there: ``(waypoints in odom, readings)`` or None.

        The robot's motion relative to where it is now is the same under every plausible
        hypothesis, so the planner works on a grid in the robot's frame: a cell is open when, under
        *every* hypothesis, it lies ``half_width + plan_margin`` clear of the map's walls (unknown
        counts as wall; near the robot less, :meth:`_need`). Over the cells reachable from the robot through open cells (Dijkstra,
        8-connected, within ``plan_range``) it predicts each hypothesis's 360 deg view (from the
        map's precomputed views, :meth:`_map_views`) and counts, for each pair of hypotheses, the
        readings [voxels] whose predicted ranges differ by more than ``view_tolerance``; a cell's
        worth is the smallest count over the pairs, capped at ``view_readings`` (a clear
        difference). The goal is the nearest cell (geodesic) worth at least 90 % of the best cell;
        None with fewer than two hypotheses or when the best cell is worth under
        ``min_view_readings`` (nothing within reach tells them apart: a symmetric room). The path is
        shortened to straight segments that stay on open cells."""
        cfg = self.config
        hyps = self._hypotheses()
        if len(hyps) < 2:
            return None
        res = cfg.plan_resolution
        n = int(math.ceil(cfg.plan_range / res))
        side = 2 * n + 1
        ax = (np.arange(side) - n) * res
        px, py = np.meshgrid(ax, ax)                       # robot frame, row = y index, col = x index
        clearance = self._clearance()
        open_ = np.ones(px.shape, dtype=bool)
        dist0 = np.hypot(px, py)
        for (hx, hy, hyaw), _ in hyps:
            c, s_ = math.cos(hyaw), math.sin(hyaw)
            col, row = self.map.info.world_to_cell(hx + c * px - s_ * py, hy + s_ * px + c * py)
            inside = self.map.info.in_bounds(col, row)
            need = self._need(clearance, hx, hy, cfg.half_width + cfg.plan_margin, dist0)
            ok = np.zeros(px.shape, dtype=bool)
            ok[inside] = clearance[row[inside], col[inside]] >= need[inside]
            open_ &= ok
        src = n * side + n
        open_.flat[src] = True                              # the robot is where it is
        dist, pred = self._geodesic(open_, src, res, cfg.plan_range)
        reach = np.isfinite(dist)
        # candidate goals: every other reachable cell (0.2 m apart), and the robot's own
        sub = np.zeros(px.shape, dtype=bool)
        sub[::2, ::2] = True
        goals = np.flatnonzero(reach & sub.ravel())
        if src not in goals:
            goals = np.append(goals, src)
        worth = self._view_worth(hyps, px.ravel()[goals], py.ravel()[goals])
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
        way = self._shortcut(pts, open_, n, res)
        odom = compose(self._odom, np.column_stack([way, np.zeros(len(way))]))
        return [(float(a), float(b)) for a, b in np.atleast_2d(odom)[:, :2]], top

    @staticmethod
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

    @staticmethod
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

    def _view_worth(self, hyps, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        """Per robot-frame goal (gx, gy): the smallest, over the pairs of hypotheses, number of
        predicted readings (voxels) that differ between their 360 deg views there, capped at
        ``view_readings``; 0 where a view is unknown (the goal off the map's view lattice)."""
        cfg = self.config
        lattice, views, step = self._map_views()
        info = self.map.info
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

    def _map_views(self):
        """The map's predicted 360 deg views on a lattice of ``view_lattice`` cells: (lattice
        (rows, cols) -> view index or -1 off the free space, views (L, view_beams) [m] with beam
        m at heading 2 pi m / view_beams in the map, the lattice step [m]). Cached per map."""
        cfg = self.config
        info = self.map.info
        key = (hash(self.map.free.tobytes()), info.resolution, info.width, info.height, info.origin_x,
               info.origin_y, cfg.view_lattice, cfg.view_beams, cfg.max_range)
        hit = _VIEWS.get(key)
        if hit is not None:
            return hit
        step = cfg.view_lattice
        lw = int(math.ceil(info.size_x / step))
        lh = int(math.ceil(info.size_y / step))
        cx = info.origin_x + (np.arange(lw) + 0.5) * step
        cy = info.origin_y + (np.arange(lh) + 0.5) * step
        gx, gy = np.meshgrid(cx, cy)
        col, row = info.world_to_cell(gx, gy)
        inside = info.in_bounds(col, row)
        ok = np.zeros(gx.shape, dtype=bool)
        ok[inside] = self.map.free[row[inside], col[inside]]
        lattice = np.full(gx.shape, -1, dtype=np.int64)
        lattice[ok] = np.arange(int(ok.sum()))
        beams = np.arange(cfg.view_beams) * 2.0 * math.pi / cfg.view_beams
        views = raycast(self._blocking, info, gx[ok][:, None], gy[ok][:, None], beams[None, :], cfg.max_range)
        out = (lattice, views, step)
        _VIEWS[key] = out
        while len(_VIEWS) > 4:
            _VIEWS.popitem(last=False)
        return out

    def safe_length(self, heading: float, length: float, front: float) -> float:
        """How far [m] (up to ``length``) a leg at ``heading`` (robot frame) may go: its corridor
        (``half_width``) clear of every reading since the latest turn began (-Inf ones at 0.3 m)
        up to ``front`` short of the nearest, its centre line on space those scans saw
        through (a ray passed it before its reading; NaN saw nothing), and free in the map under
        every plausible hypothesis."""
        cfg = self.config
        scans = [(p, h, r) for _, p, h, r in self._look_scans]
        if not scans:
            return 0.0
        pts = stitch_scans(scans, self._odom, voxel=cfg.voxel, max_range=cfg.max_range)
        near = self._too_near_points(self._look_scans)
        blocking = np.vstack([pts, near]) if len(near) else pts
        hs = np.array([heading])
        free = free_leg_lengths(blocking, hs, np.array([True]), cfg.half_width, length + front)
        free = np.minimum(free, self._map_free_lengths(hs, length + front))
        out = min(length, float(free[0]) - front)
        return max(0.0, min(out, self._seen_through(heading, length)))

    def _seen_through(self, heading: float, length: float) -> float:
        """How far along ``heading`` (robot frame) the scans since the latest turn began saw
        through the centre line: a ray passed (up to 0.1 m short of its reading) through each
        0.1 m cell on it or a neighbour; the first 0.15 m are the robot's own place."""
        cfg = self.config
        res, half = 0.1, cfg.max_range + 0.5
        info = GridInfo(res, int(2 * half / res), int(2 * half / res), -half, -half)
        seen = np.zeros(info.shape, dtype=bool)
        inv = invert(self._odom)
        for _, pose, h, r in self._look_scans[::2]:
            ox, oy, oyaw = compose(inv, pose)
            reach = np.where(r == np.inf, cfg.max_range, np.where(np.isfinite(r), np.minimum(r, cfg.max_range), 0.0)) - 0.1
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

    def _start_turn(self) -> None:
        self._phase = TURN
        self._turned = 0.0
        self._last_yaw = None
        self._turn_scans = []
        self._look_scans = []

    def _fail(self, message: str) -> Tuple[float, float]:
        self.status, self.message = FAILED, message
        self._say("localisation failed: " + message)
        return 0.0, 0.0

    def _say(self, text: str) -> None:
        self.log.append(text)
