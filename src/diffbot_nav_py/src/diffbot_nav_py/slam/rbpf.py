"""Rao-Blackwellised particle filter SLAM in the manner of gmapping (Grisetti et al. 2007).

Each particle carries a pose and its own occupancy map (:class:`ParticleMaps`). Per scan:
1. every particle is moved by the odometry step with sampled noise (:mod:`.motion`);
2. if the robot has travelled ``linearUpdate`` or turned ``angularUpdate`` since the last
   processed scan (or ``temporalUpdate`` s passed, or this is the first scan), the scan is
   processed: each particle is scan-matched against its own map (:mod:`.matcher`), keeping the
   odometry pose when the score is below ``minimumScore``; its log-weight grows by the scan's
   log-likelihood at the pose it keeps (as upstream); weights are normalised with gmapping's smoothing
   ``w ∝ exp((l - l_max) / (ogain N))``; when ``N_eff / N < resampleThreshold`` the particles
   (and their maps) are resampled systematically; finally the scan is registered into every
   particle's map at its pose.
The best particle (largest accumulated log-likelihood, as gmapping's weightSum) gives the map,
the trajectory (through the ancestry recorded at each update) and map→odom.
No ROS here: the node and the offline tools feed :class:`Scan` objects and odometry poses.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from diffbot_base.geometry import compose, inverse, relative, wrap_angle

from ..grid import GridInfo
from ..mapio import OccupancyMap
from .config import GmappingConfig
from .maps import ParticleMaps
from .matcher import climb, log_likelihood
from .motion import sample_motion
from .scan import Scan, prepare_scan

log = logging.getLogger(__name__)

MIN_PRIOR_XY = 0.02    # m, floor of the matcher prior's width (priorWeight > 0)
MIN_PRIOR_YAW = 0.01   # rad


@dataclass
class _Step:
    stamp: float
    poses: np.ndarray    # (N, 3) particle poses after this update (after resampling)
    parents: np.ndarray  # (N,) index of each particle in the previous step's array


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices drawn by low-variance (systematic) resampling of normalised weights."""
    n = len(weights)
    positions = (rng.random() + np.arange(n)) / n
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0
    return np.minimum(np.searchsorted(cumulative, positions, side="right"), n - 1)


def normalised_weights(log_weights: np.ndarray, ogain: float) -> np.ndarray:
    """gmapping's normalisation: w_i ∝ exp((l_i - max l) / (ogain · N))."""
    gain = 1.0 / (ogain * len(log_weights))
    w = np.exp(gain * (log_weights - np.max(log_weights)))
    return w / w.sum()


def neff(weights: np.ndarray) -> float:
    """Effective sample size 1 / Σ w² of normalised weights."""
    return float(1.0 / np.sum(np.square(weights)))


def entropy(weights: np.ndarray) -> float:
    """-Σ w log w of normalised weights (0 for one particle, log N for uniform weights)."""
    w = weights[weights > 0]
    return float(-np.sum(w * np.log(w)))


class GridSlam:
    """The filter. ``process`` one scan at a time with the odometry pose of the base at its stamp."""

    def __init__(self, config: GmappingConfig = GmappingConfig(),
                 rng: Optional[np.random.Generator] = None) -> None:
        self.config = config
        if rng is None:
            rng = np.random.default_rng(None if config.seed < 0 else config.seed)
        self.rng = rng
        n = config.particles
        self.poses = np.zeros((n, 3))
        self.log_weights = np.zeros(n)    # since the last resampling
        self.weight_sum = np.zeros(n)     # accumulated over the whole run (best particle)
        self.maps = ParticleMaps(n, config.delta, config.xmin, config.ymin)
        self.max_range: Optional[float] = None
        self.max_urange: Optional[float] = None
        self.last_odom: Optional[np.ndarray] = None
        self.odom_at_update: Optional[np.ndarray] = None
        self.last_update_stamp: Optional[float] = None
        self.linear_distance = 0.0
        self.angular_distance = 0.0
        self.scans_seen = 0
        self.updates = 0
        self.resamples = 0
        self.neff = float(n)
        self.last_scores = np.zeros(n)
        self.history: List[_Step] = []

    # filter -----------------------------------------------------------------------------
    def process(self, scan: Scan, odom_pose, range_min: float = 0.0, range_max: float = np.inf) -> bool:
        """Feed one scan (base frame) with the base's odometry pose (x, y, yaw) at its stamp.

        ``range_min``/``range_max`` are the scan's own limits; maxRange/maxUrange default from
        the first scan as upstream. Returns True if the scan was processed (a filter update).
        """
        odom = np.asarray(odom_pose, dtype=float).reshape(3)
        if not np.all(np.isfinite(odom)):
            raise ValueError(f"odometry pose is not finite: {odom.tolist()}")
        cfg = self.config
        if self.max_range is None:
            if not np.isfinite(range_max) and cfg.maxRange <= 0:
                raise ValueError("maxRange unset and the scan has no finite range_max")
            self.max_range, self.max_urange = cfg.ranges_for(float(range_max))
        self.scans_seen += 1
        first = self.last_odom is None
        if first:
            self.poses[:] = odom
        else:
            self.poses = sample_motion(self.poses, self.last_odom, odom, cfg.srr, cfg.srt, cfg.str, cfg.stt,
                                       self.rng)
            move = relative(self.last_odom, odom)
            self.linear_distance += float(np.hypot(move[0], move[1]))
            self.angular_distance += abs(float(move[2]))
        self.last_odom = odom
        due = (first or self.updates == 0 or self.linear_distance >= cfg.linearUpdate
               or self.angular_distance >= cfg.angularUpdate
               or (cfg.temporalUpdate >= 0 and self.last_update_stamp is not None
                   and scan.stamp - self.last_update_stamp > cfg.temporalUpdate))
        if not due:
            return False
        prepared = prepare_scan(scan, range_min, self.max_range, self.max_urange)
        parents = np.arange(cfg.particles)
        if self.updates > 0:
            points = prepared.hit_points[::cfg.lskip + 1]
            prior = None
            if cfg.priorWeight > 0:
                # width of the pull: the motion model's noise over the motion since the last update
                sigma_xy = cfg.srr * self.linear_distance + cfg.srt * self.angular_distance + MIN_PRIOR_XY
                sigma_yaw = cfg.stt * self.angular_distance + cfg.str * self.linear_distance + MIN_PRIOR_YAW
                # centred on each particle's odometry prediction (its pose at the last update moved
                # by the odometry since), not on the noise-sampled pose: where the scan says
                # nothing (along a wall) the particle stays where the odometry puts it
                predicted = compose(self.history[-1].poses, relative(self.odom_at_update, odom))
                prior = (cfg.priorWeight, sigma_xy, sigma_yaw, predicted)
            fields, matched, scores = climb(self.maps, self.poses, points, cfg.occ_thresh, cfg.kernelSize,
                                            cfg.sigma, cfg.lsigma, cfg.lstep, cfg.astep, cfg.iterations,
                                            prior=prior)
            good = scores > cfg.minimumScore
            if prior is not None and cfg.priorGate > 0:
                # a correction beyond priorGate motion-noise stds is a slide, not a fix: keep odometry
                d = matched - predicted
                dyaw = wrap_angle(d[:, 2])
                good &= ((np.hypot(d[:, 0], d[:, 1]) <= cfg.priorGate * sigma_xy)
                         & (np.abs(dyaw) <= cfg.priorGate * sigma_yaw))
            if not good.all():
                log.debug("scan match score below minimumScore for %d particles", int((~good).sum()))
            self.poses = np.where(good[:, None], matched, self.poses)
            # the weight is the scan's likelihood at the pose the particle keeps (upstream computes it
            # after choosing between the match and the odometry pose)
            loglik = np.zeros(cfg.particles) if fields is None else log_likelihood(fields, self.poses, points)
            self.last_scores = scores
            self.log_weights += loglik
            self.weight_sum += loglik
            weights = normalised_weights(self.log_weights, cfg.ogain)
            self.neff = neff(weights)
            if self.neff < cfg.resampleThreshold * cfg.particles:
                parents = systematic_resample(weights, self.rng)
                self.poses = self.poses[parents]
                self.weight_sum = self.weight_sum[parents]
                self.log_weights = np.zeros(cfg.particles)
                self.maps.resample(parents)
                self.resamples += 1
        self.maps.register(self.poses, prepared)
        self.history.append(_Step(scan.stamp, self.poses.copy(), parents))
        self.updates += 1
        self.odom_at_update = odom
        self.last_update_stamp = scan.stamp
        self.linear_distance = self.angular_distance = 0.0
        return True

    # read-out ----------------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """Normalised particle weights (gmapping's smoothing)."""
        return normalised_weights(self.log_weights, self.config.ogain)

    @property
    def entropy(self) -> float:
        """Entropy of the pose distribution: -Σ w log w of the normalised weights."""
        return entropy(self.weights)

    @property
    def best_index(self) -> int:
        return int(np.argmax(self.weight_sum))

    @property
    def best_pose(self) -> np.ndarray:
        """Best particle's pose now (after the motion of the last scan)."""
        return self.poses[self.best_index].copy()

    def map_to_odom(self) -> np.ndarray:
        """map→odom (x, y, yaw) from the best particle at the last update (identity before)."""
        if not self.history or self.odom_at_update is None:
            return np.zeros(3)
        pose = self.history[-1].poses[self.best_index]
        return compose(pose, inverse(self.odom_at_update))

    def trajectory(self, particle: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray]:
        """(stamps (K,), poses (K, 3)) of one particle's ancestry at each update (default: best)."""
        if not self.history:
            return np.zeros(0), np.zeros((0, 3))
        i = self.best_index if particle is None else int(particle)
        stamps, poses = [], []
        for step in reversed(self.history):
            stamps.append(step.stamp)
            poses.append(step.poses[i])
            i = int(step.parents[i])
        return np.array(stamps[::-1]), np.array(poses[::-1])

    def occupancy_map(self, particle: Optional[int] = None) -> OccupancyMap:
        """The map of the best (or given) particle as an OccupancyMap covering at least xmin..ymax."""
        cfg = self.config
        i = self.best_index if particle is None else int(particle)
        res = cfg.delta
        bw = int(round((cfg.xmax - cfg.xmin) / res))
        bh = int(round((cfg.ymax - cfg.ymin) / res))
        _, h, w = self.maps.hits.shape
        c0 = min(0, self.maps.col0)
        r0 = min(0, self.maps.row0)
        c1 = max(bw, self.maps.col0 + w)
        r1 = max(bh, self.maps.row0 + h)
        data = np.full((r1 - r0, c1 - c0), -1, dtype=np.int8)
        if h and w:
            dr, dc = self.maps.row0 - r0, self.maps.col0 - c0
            data[dr:dr + h, dc:dc + w] = self.maps.occupancy(i, cfg.occ_thresh)
        info = GridInfo(res, c1 - c0, r1 - r0, cfg.xmin + c0 * res, cfg.ymin + r0 * res)
        return OccupancyMap(data, info)
