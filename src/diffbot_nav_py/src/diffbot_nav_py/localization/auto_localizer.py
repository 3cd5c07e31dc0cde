"""Global localisation without a pose, as a state machine (no rospy): turn, search, decide, drive.

:class:`AutoLocalizer` localises a robot that knows its map but not where it is in it:

1. **turn** a full turn on the spot at ``turn_rate``, keeping a scan every ``scan_period`` s;
2. **search**: stitch every scan kept so far (the turns and the legs between them) into one point
   set in the frame of the robot's latest odometry pose (:func:`.scan_stitching.stitch_scans`) and
   score it against the likelihood field of the map's wall surfaces over every free cell and heading
   (:class:`.global_search.GlobalSearch`, branch and bound): ranked, distinct candidate places;
3. **decide** (:func:`.decision.decide`): accept the best place only when it is *clearly ahead of the best
   other place* — its score at least ``min_score`` and the runner-up's below ``accept_ratio`` of
   it. Never on its own fit alone: a look-alike place can fit a turn's scans as well as the true
   one (two identical rooms, a symmetric hall, a long corridor), and then only the margin tells;
4. otherwise **drive towards a place that tells the candidates apart**: a route planned in the
   robot's frame over cells free under every plausible hypothesis, to the nearest place where
   their predicted 360 deg views differ the most (:mod:`.route_planning`); legs of at most
   ``leg`` follow it, and after each the localiser searches again (the camera looked ahead while
   driving) and re-plans, without turning. It turns a full turn again only at the goal (to see
   the view that differs), or where the next leg was not seen free. A leg must be safe
   (:meth:`AutoLocalizer.safe_length`: clear of what the scans since the latest turn saw, on
   space they saw through, free in the map under every plausible hypothesis) and the live view
   ahead must confirm it (:meth:`AutoLocalizer.ahead_clear`); see :mod:`.leg_safety`. Legs only go
   forwards. Where no place within reach tells the hypotheses apart (a symmetric room), it falls
   back to the leg the last turn saw free where the candidates' predicted views differ most, and
   turns again after it;
5. give up after ``timeout`` s (or ``max_legs`` legs) with a clear message naming the best two
   places and their scores, rather than accept a guess.

Candidates that put the robot's centre within ``min_clearance`` of a non-free cell (its body
would be in a wall: a fit slid into a corner) are dropped before the decision
(:func:`.decision.rescore`).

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
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import compose, inverse, wrap_angle
from diffbot_base.params import check_ranges, param_error, ranged

from ..mapio import OccupancyMap
from . import leg_safety, route_planning
from .candidates import Candidate
from .decision import decide, rescore
from .global_search import GlobalSearch
from .localizer_map import LocalizerMap, wall_surface
from .scan_stitching import stitch_scans

RUNNING, LOCALIZED, FAILED = "running", "localized", "failed"
TURN, FACE, DRIVE, SEARCH = "turn", "face", "drive", "search"


@dataclass(frozen=True)
class AutoLocalizerConfig:
    """Parameters (the node's private parameters of the same names)."""

    turn_rate: float = ranged(0.4, gt=0, finite=True)    # [rad/s] the turns on the spot
    speed: float = ranged(0.15, gt=0, finite=True)       # [m/s] the legs
    leg: float = ranged(1.0, gt=0, finite=True)          # [m] longest leg
    min_leg: float = ranged(0.3, gt=0, finite=True)      # [m] shorter free space than this is no leg
    min_front: float = ranged(0.6, ge=0)                 # [m] a leg ends this far short of the nearest reading ahead
    half_width: float = ranged(0.225, gt=0, finite=True)  # [m] half the corridor a leg needs (robot 0.125 + margin)
    timeout: float = ranged(90.0, gt=0, finite=True)     # [s] give up after this long
    max_legs: int = ranged(40, ge=0)                     # ... or after this many legs
    accept_ratio: float = ranged(0.95, gt=0, lt=1)       # the runner-up must score below this share of the best ...
    min_margin: float = ranged(20.0, gt=0, finite=True)  # ... and the best explain this many readings more than it
    min_score: float = ranged(0.5, gt=0, finite=True)    # the best must score at least this (mean likelihood 0..1)
    min_points: int = ranged(50, ge=0)                   # fewer stitched readings than this: nothing to search with
    max_range: float = ranged(4.0, gt=0, finite=True)    # [m] readings used (the Kinect's useful range)
    scan_period: float = ranged(0.25, gt=0, finite=True)  # [s] keep a scan this often
    voxel: float = ranged(0.05, gt=0, finite=True)       # [m] thinning of the stitched points
    sigma: float = ranged(0.1, gt=0, finite=True)        # [m] likelihood field exp(-d^2 / 2 sigma^2)
    max_dist: float = ranged(0.5, gt=0, finite=True)     # [m] ... zero beyond
    min_separation: float = ranged(1.0, gt=0, finite=True)  # [m] two candidates closer than this (and than ...)
    min_angle_separation: float = ranged(math.radians(45.0), gt=0, finite=True)  # ... this in heading) are one place
    max_candidates: int = ranged(8, ge=2)
    plausible: float = 0.8            # candidates scoring this share of the best steer the legs
    search_candidates: int = 24       # candidates the search returns for re-scoring
    min_clearance: float = 0.1        # [m] a candidate this near a wall has the robot's body in it
    plan_clearance: float = 0.15      # [m] a candidate this near a wall does not steer the legs
    free_weight: float = ranged(1.0, ge=0)               # a ray through a wall costs as much as an endpoint on one gains
    free_spacing: float = ranged(0.3, gt=0)              # [m] samples along each ray for the free-space check ...
    free_margin: float = ranged(0.3, ge=0)               # [m] ... up to this short of its reading
    heading_bins: int = ranged(36, ge=4)                 # leg headings considered (every 10 deg)
    view_beams: int = ranged(72, ge=8)                   # beams of a predicted 360 deg view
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
        check_ranges(self)
        for name in ("max_legs", "min_points", "max_candidates", "heading_bins", "view_beams"):
            value = getattr(self, name)
            if not float(value).is_integer():
                raise param_error(name, "a whole number", value)


def map_search(occupancy_map: OccupancyMap, config: AutoLocalizerConfig) -> GlobalSearch:
    """The global search of a map as the localiser uses it: the likelihood field of the walls'
    surfaces (:func:`.localizer_map.wall_surface`), not of every occupied cell. Over free space
    the two are the same; inside a solid wall mass the field falls off with the depth, so a
    place that explains readings as lying inside a wall (the symmetric hall's half-turn twin of
    the recess, a pose that puts a whole turn into the mass behind a wall) scores what it
    deserves. On a map whose walls are a few cells thick with unknown space behind them (a SLAM
    map) it changes little."""
    return GlobalSearch(wall_surface(occupancy_map.occupied), occupancy_map.free, occupancy_map.info,
                        sigma=config.sigma, max_dist=config.max_dist)


class AutoLocalizer:
    """The turn / search / leg state machine; see the module docstring."""

    def __init__(self, occupancy_map: OccupancyMap, config: AutoLocalizerConfig = AutoLocalizerConfig(),
                 search: Optional[GlobalSearch] = None) -> None:
        self.config = config
        self.map = occupancy_map
        self.search = search if search is not None else map_search(occupancy_map, config)
        self._map = LocalizerMap(occupancy_map)     # its distance grids and predicted views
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
        front = self.config.min_front if front is None else front
        return leg_safety.ahead_clear(self._latest, self._mount, length, front, self.config)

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
            self.map_odom = tuple(float(v) for v in compose((best.x, best.y, best.yaw), inverse(self.reference)))
            self.covariance = np.array(best.covariance, dtype=float)
            self.status = LOCALIZED
            self.message = "localised: " + decision.reason

    def _rescore(self, found: List[Candidate], points: np.ndarray, scans) -> List[Candidate]:
        """The search's candidates, re-ranked with the free-space evidence (:func:`.decision.rescore`)."""
        return rescore(found, points, scans, self.reference, self._map, self.config)

    def _choose_leg(self) -> Optional[Tuple[float, float]]:
        """(heading in the odom frame, length) of the most telling leg the last turn saw free."""
        leg = leg_safety.choose_leg(self._turn_scans, self._odom, self.candidates, self.reference, self._hypotheses(),
                              self._map, self.config)
        if leg is None:
            return None
        heading, length, utility = leg
        self._say(f"localising: leg of {length:.2f} m at {math.degrees(heading):.0f} deg "
                  f"(odom) where the candidates' views differ most ({utility:.2f})")
        return heading, length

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
        hyps = self._hypotheses()
        plan = route_planning.plan_route(hyps, self._odom, self._map, cfg)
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
            if route_planning.blind_ahead(hyps, rel, self._map, cfg):
                continue
            length = leg_safety.safe_length(self._look_scans, self._odom, hyps, rel,
                                      want if off == 0.0 else min(want, cfg.leg * math.cos(math.radians(off))),
                                      cfg.route_front, self._map, cfg)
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
                  f"{route_planning.route_length(self._odom, route):.1f} m route to where the candidates' "
                  f"views differ ({utility:.0f} readings)")
        return float(heading), float(length)

    def _hypotheses(self) -> List[route_planning.Hypothesis]:
        """The plausible candidates as (the robot's pose now in the map, score)
        (:func:`.route_planning.hypotheses`)."""
        return route_planning.hypotheses(self.candidates, self.reference, self._odom, self._map, self.config)

    def plan_route(self):
        """Where to look from, and how to get there: ``(waypoints in odom, readings)`` or None
        (:func:`.route_planning.plan_route` over the plausible hypotheses)."""
        return route_planning.plan_route(self._hypotheses(), self._odom, self._map, self.config)

    def safe_length(self, heading: float, length: float, front: float) -> float:
        """How far [m] (up to ``length``) a leg at ``heading`` (robot frame) may go, keeping
        ``front`` to a reading: clear of every reading since the latest turn began, on space those
        scans saw through, free in the map under every plausible hypothesis (:func:`.leg_safety.safe_length`)."""
        return leg_safety.safe_length(self._look_scans, self._odom, self._hypotheses(), heading, length, front,
                                self._map, self.config)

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
