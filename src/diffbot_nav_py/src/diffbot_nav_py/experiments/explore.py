"""Driving for global localisation (no rospy): turn a full turn, then drive a short leg towards the
most open heading seen during the turn, turn again, and so on, until the caller sees the cloud
converge.

Turning on the spot shows amcl one place only. Where two places look alike through the Kinect's
57 deg view (the lobby's two halves, each with a pillar, a wall and open floor) the cloud can keep
both hypotheses for as long as the robot turns there; a leg of a metre changes what each hypothesis
predicts, and the wrong one dies. This is the "drive around" of the thesis's global localisation
(SPEC §7.2), done by the main job without a map: the policy only uses the scan, in the odometry
frame, so it works whatever amcl believes. The safety layer (collision_monitor) still sits between
it and the base.

Poses are (x, y, yaw) in the odometry frame; scans are (angles relative to the robot's heading,
ranges) with NaN for no reading and +Inf for nothing within range.
"""
from __future__ import annotations

import math

import numpy as np

from diffbot_base.kinematics import wrap_angle as wrap

from ..evaluation import distance_lookup

TURN, FACE, DRIVE = "turn", "face", "drive"


class LocalisationDrive:
    """The turn / face / drive state machine. ``add_scan`` records, per heading bin in the odometry
    frame, the nearest reading seen during the current turn; ``command`` returns (v, w)."""

    def __init__(self, turn_rate: float = 0.3, speed: float = 0.15, leg: float = 1.0,
                 min_front: float = 0.8, full_turn: float = 2.0 * math.pi, bins: int = 36,
                 max_range: float = 4.0, front_half_angle: float = math.radians(15.0),
                 leg_timeout: float = 20.0) -> None:
        if bins < 4:
            raise ValueError("bins must be >= 4")
        self.turn_rate, self.speed, self.leg = float(turn_rate), float(speed), float(leg)
        self.min_front, self.full_turn, self.max_range = float(min_front), float(full_turn), float(max_range)
        self.front_half_angle, self.leg_timeout = float(front_half_angle), float(leg_timeout)
        self.bins = int(bins)
        self.phase = TURN
        self.legs = 0
        self._clearance = np.full(self.bins, np.inf)   # nearest reading per heading bin this turn
        self._seen = np.zeros(self.bins, dtype=bool)
        self._front = math.inf                       # nearest reading ahead in the latest scan
        self._turned = 0.0
        self._last_yaw = None
        self._target = None                          # (heading, distance) of the next leg
        self._leg_start = None                       # (x, y, t)
        self._last_leg_heading = None

    def _bin(self, headings: np.ndarray) -> np.ndarray:
        return (np.floor((np.mod(headings, 2.0 * math.pi)) / (2.0 * math.pi) * self.bins).astype(int)) % self.bins

    def add_scan(self, pose, angles, ranges) -> None:
        angles = np.asarray(angles, dtype=float)
        ranges = np.asarray(ranges, dtype=float)
        seen = ~np.isnan(ranges)
        r = np.where(np.isinf(ranges), self.max_range, np.minimum(ranges, self.max_range))
        ahead = seen & (np.abs(angles) <= self.front_half_angle)
        self._front = float(r[ahead].min()) if ahead.any() else math.inf
        if not seen.any():
            return
        idx = self._bin(pose[2] + angles[seen])
        np.minimum.at(self._clearance, idx, r[seen])     # several beams may share a bin
        self._seen[idx] = True

    def best_heading(self):
        """(heading, clearance) of the most open bin seen this turn, a leg straight back where the
        robot came from counting half; None if nothing was seen."""
        if not self._seen.any():
            return None
        score = np.where(self._seen, self._clearance, 0.0)
        centres = (np.arange(self.bins) + 0.5) * 2.0 * math.pi / self.bins
        if self._last_leg_heading is not None:
            off = np.angle(np.exp(1j * (centres - self._last_leg_heading - math.pi)))
            back = np.abs(off) < math.radians(60.0)
            score[back] *= 0.5
        # a bin is only as open as its neighbours: the robot is wider than a 10 deg bin
        padded = np.concatenate([score[-1:], score, score[:1]])
        score = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
        i = int(np.argmax(score))
        return wrap(centres[i]), float(score[i])

    def command(self, pose, t: float):
        x, y, yaw = pose
        if self._last_yaw is not None:
            self._turned += abs(wrap(yaw - self._last_yaw))
        self._last_yaw = yaw
        if self.phase == TURN:
            if self._turned < self.full_turn:
                return 0.0, self.turn_rate
            best = self.best_heading()
            distance = min(self.leg, best[1] - self.min_front) if best else 0.0
            if best is None or distance < 0.2:
                self._start_turn()                    # nowhere to go: look again
                return 0.0, self.turn_rate
            self._target = (best[0], distance)
            self.phase = FACE
        if self.phase == FACE:
            err = wrap(self._target[0] - yaw)
            if abs(err) > 0.05:
                return 0.0, math.copysign(min(self.turn_rate, max(0.1, 1.5 * abs(err))), err)
            self.phase = DRIVE
            self._leg_start = (x, y, t)
        # DRIVE
        x0, y0, t0 = self._leg_start
        driven = math.hypot(x - x0, y - y0)
        if driven >= self._target[1] or self._front < self.min_front or t - t0 > self.leg_timeout:
            self.legs += 1
            self._last_leg_heading = self._target[0]
            self._start_turn()
            return 0.0, 0.0
        err = wrap(self._target[0] - yaw)
        return self.speed, max(-self.turn_rate, min(self.turn_rate, 1.0 * err))

    def _start_turn(self) -> None:
        self.phase = TURN
        self._turned = 0.0
        self._clearance[:] = np.inf
        self._seen[:] = False
        self._front = math.inf


class ScanFit:
    """How well scans fit a map at given poses: the share of the finite readings whose endpoint lies
    within ``tolerance`` of an occupied cell. A cloud that has collapsed on a look-alike place fits
    the scans of the turn that led there badly (the true place fits them within the map's error),
    so the caller can call global_localization again instead of driving on a wrong pose."""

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
