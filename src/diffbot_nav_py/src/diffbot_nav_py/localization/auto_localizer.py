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
4. otherwise **drive a leg**: among the headings the last turn saw free (forward only, the
   robot's width plus a margin clear of every reading for the leg's length plus ``min_front``)
   choose the one where the candidates' predicted views at the leg's end differ most
   (ray casts on the map from each candidate's predicted pose, weighted by their scores) — the
   leg that best tells them apart; drive it, turn again, search again with all scans;
5. give up after ``timeout`` s (or ``max_legs`` legs) with a clear message naming the best two
   places and their scores, rather than accept a guess.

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
from dataclasses import dataclass, replace
from typing import List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.kinematics import wrap_angle

from ..evaluation import compose, invert
from ..grid import distance_field, raycast
from ..mapio import OccupancyMap
from .global_search import Candidate, GlobalSearch, stitch_scans

RUNNING, LOCALIZED, FAILED = "running", "localized", "failed"
TURN, FACE, DRIVE = "turn", "face", "drive"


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
    max_legs: int = 6                 # ... or after this many legs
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
    free_weight: float = 1.0          # a ray through a wall costs as much as an endpoint on one gains
    free_spacing: float = 0.3         # [m] samples along each ray for the free-space check ...
    free_margin: float = 0.3          # [m] ... up to this short of its reading
    heading_bins: int = 36            # leg headings considered (every 10 deg)
    view_beams: int = 72              # beams of a predicted 360 deg view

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
           min_score: float) -> Decision:
    """Accept the best candidate only if it scores at least ``min_score`` and the best *other*
    place scores below ``accept_ratio`` times it and at least ``min_margin`` readings' worth
    (score difference x ``points``) less. Scores are mean likelihoods per reading, so the margin
    counts how many more readings the best place explains: the evidence that tells two places
    apart, which a ratio alone hides when most readings fit both (a symmetric hall)."""
    if not candidates:
        return Decision(False, "no place in the map fits the scans", 1.0, 0.0)
    best = candidates[0]
    second = candidates[1].score if len(candidates) > 1 else 0.0
    ratio = second / best.score if best.score > 0 else 1.0
    margin = (best.score - second) * points
    if best.score < min_score:
        return Decision(False, f"the best place fits the scans too poorly (score {best.score:.2f} < "
                               f"{min_score:.2f})", ratio, margin)
    if ratio > accept_ratio or margin < min_margin:
        other = candidates[1]
        return Decision(False, f"a look-alike place fits nearly as well: ({best.x:.2f}, {best.y:.2f}, "
                               f"{math.degrees(best.yaw):.0f} deg) scores {best.score:.3f}, "
                               f"({other.x:.2f}, {other.y:.2f}, {math.degrees(other.yaw):.0f} deg) "
                               f"{other.score:.3f} (ratio {ratio:.3f}, margin {margin:.0f} of {points} readings; "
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
        self._odom: Optional[Tuple[float, float, float]] = None
        self._mount = (0.0, 0.0, 0.0)             # the scan's origin in the base frame
        self._latest = None                        # the latest scan (base-frame headings, ranges)
        self._t0: Optional[float] = None
        self._now = 0.0
        self._phase = TURN
        self._turned = 0.0
        self._last_yaw: Optional[float] = None
        self._target: Optional[Tuple[float, float]] = None   # leg (heading in odom, length)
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
            self._search_and_decide()
            if self.status != RUNNING:
                return 0.0, 0.0
            if self.legs >= cfg.max_legs:
                return self._fail(f"gave up after {cfg.max_legs} legs: {self.message}")
            target = self._choose_leg()
            if target is None:
                self._say("localising: no free heading for a leg; turning again")
                self._start_turn()
                return 0.0, cfg.turn_rate
            self._target = target
            self._phase = FACE
        if self._phase == FACE:
            err = float(wrap_angle(self._target[0] - yaw))
            if abs(err) > 0.05:
                return 0.0, math.copysign(min(cfg.turn_rate, max(0.1, 1.5 * abs(err))), err)
            if self.ahead_clear(self._target[1]) < cfg.min_leg:
                # the live view along the leg disagrees with the turn (too near to see, or in the
                # way): no leg this way; look again
                self._say("localising: the view ahead is not clear for the leg; turning again")
                self._start_turn()
                return 0.0, 0.0
            self._phase = DRIVE
            self._leg_start = (x, y, t)
        x0, y0, t_start = self._leg_start
        driven = math.hypot(x - x0, y - y0)
        blocked = self.ahead_clear(self._target[1] - driven) < min(cfg.min_leg, self._target[1] - driven)
        if driven >= self._target[1] or blocked or t - t_start > self._target[1] / cfg.speed + 10.0:
            self.legs += 1
            self._say(f"localising: leg {self.legs} driven ({driven:.2f} m{', stopped: something ahead' if blocked else ''}); "
                      "turning again")
            self._start_turn()
            return 0.0, 0.0
        err = float(wrap_angle(self._target[0] - yaw))
        return cfg.speed, max(-cfg.turn_rate, min(cfg.turn_rate, err))

    def ahead_clear(self, length: float) -> float:
        """How far [m] the latest scan shows the robot's corridor (``half_width``) free straight
        ahead, keeping ``min_front`` to a reading, capped at ``length``; 0 when the middle of the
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
        free = float(along[ahead].min()) - cfg.min_front if ahead.any() else cfg.max_range - cfg.min_front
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
        decision = decide(self.candidates, len(points), cfg.accept_ratio, cfg.min_margin, cfg.min_score)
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
        """The search's candidates re-ranked with the free-space evidence: from each score, the
        share (per endpoint, times ``free_weight``) of the points the rays saw through that land
        inside a wall there (an occupied cell at least two cells from the nearest free one, so that
        rays grazing a wall at the true place, off by the search's half-cell steps, do not count)."""
        cfg = self.config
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
        plausible candidates (the top four scoring at least ``plausible`` of the best): what the
        camera cannot see (too near, too dark) the map may still know, and under every place the
        robot may be at the leg must be free."""
        cfg = self.config
        if not self.candidates:
            return np.full(len(headings), max_length)
        clearance = self._clearance()
        rel = compose(invert(self.reference), self._odom)
        steps = np.arange(0.0, max_length + 1e-9, 0.5 * self.map.info.resolution)
        out = np.full(len(headings), max_length)
        for c in self._plausible():
            x, y, yaw = compose((c.x, c.y, c.yaw), rel)
            a = yaw + headings[:, None]
            col, row = self.map.info.world_to_cell(x + steps[None, :] * np.cos(a), y + steps[None, :] * np.sin(a))
            inside = self.map.info.in_bounds(col, row)
            ok = np.zeros(col.shape, dtype=bool)
            ok[inside] = clearance[row[inside], col[inside]] > cfg.half_width
            first_bad = np.where(ok.all(axis=1), len(steps), np.argmin(ok, axis=1))
            out = np.minimum(out, np.where(first_bad >= len(steps), max_length, steps[np.maximum(first_bad - 1, 0)]))
        return out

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

    def _too_near_points(self) -> np.ndarray:
        """-Inf readings of the last turn (something within range_min) as points at 0.3 m."""
        pts = []
        for _, p, h, r in self._turn_scans:
            near = r == -np.inf
            if near.any():
                rel = compose(invert(self._odom), p)
                a = rel[2] + h[near]
                pts.append(np.column_stack([rel[0] + 0.3 * np.cos(a), rel[1] + 0.3 * np.sin(a)]))
        return np.vstack(pts) if pts else np.zeros((0, 2))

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

    def _start_turn(self) -> None:
        self._phase = TURN
        self._turned = 0.0
        self._last_yaw = None
        self._turn_scans = []

    def _fail(self, message: str) -> Tuple[float, float]:
        self.status, self.message = FAILED, message
        self._say("localisation failed: " + message)
        return 0.0, 0.0

    def _say(self, text: str) -> None:
        self.log.append(text)
