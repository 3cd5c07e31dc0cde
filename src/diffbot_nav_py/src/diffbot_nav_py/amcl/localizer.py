"""The amcl node's logic without ROS: update gating, resampling cadence, map->odom.

``Localizer`` owns the map model and the particle filter and reproduces amcl_node's
laserReceived: the first scan after (re)initialisation sets the odometry reference, updates
the filter with the scan (sensor only, no motion; it counts towards resample_interval) and
forces a pose publication; later scans update the filter (motion, then sensor) only when the
odometry moved more than update_min_d in x or in y (per axis) or update_min_a in yaw since the
last update, or when an update was requested; every resample_interval-th sensor update
resamples. The pose (heaviest cluster) is published on resampling or a forced publication;
the map->odom correction it implies is kept and re-sent by the node on every scan.

Poses are (x, y, yaw) tuples [m, m, rad]; odometry poses are odom->base at the scan stamp.

diffbot extension (``use_odom_covariance``): the node passes the x/y pose variances of every
odometry message to ``set_odometry_covariance``; each motion update multiplies the motion noise
standard deviations by the largest factor clamp(sqrt(max(var_x, var_y) / nominal), 1, max_scale)
reported since the previous update (so a short slip between two updates is not missed), and the
next interval starts from the latest report. Without reports the factor is 1 (upstream).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple, Union

import numpy as np

from diffbot_base.geometry import as_tuple, compose, inverse

from ..mapio import OccupancyMap
from .cluster import Estimate
from .config import AmclConfig
from .filter import ParticleFilter
from .motion import odometry_delta
from .sensor import LaserData, MapModel

Pose2D = Tuple[float, float, float]


@dataclass
class ScanOutcome:
    """What one scan changed, for the node to publish."""

    updated: bool = False        # motion + sensor update ran
    resampled: bool = False      # the resample cadence was hit
    publish_pose: bool = False   # publish amcl_pose (resampled or first scan after init)
    estimate: Optional[Estimate] = None
    map_odom: Optional[Pose2D] = None  # latest correction (None until the first pose)


class Localizer:
    """Map + particle filter + amcl_node's update rules."""

    def __init__(self, config: AmclConfig = AmclConfig(), rng: Optional[np.random.Generator] = None):
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(
            None if config.seed < 0 else config.seed)
        self.map: Optional[MapModel] = None
        self.filter: Optional[ParticleFilter] = None
        self.initial_mean: Pose2D = (config.initial_pose_x, config.initial_pose_y, config.initial_pose_a)
        self.initial_cov = np.diag([config.initial_cov_xx, config.initial_cov_yy, config.initial_cov_aa])
        self.pending_pose: Optional[Tuple[Pose2D, np.ndarray]] = None
        self.pf_init = False              # odometry reference taken since the last (re)init
        self.odom_ref: Optional[Pose2D] = None
        self.resample_count = 0
        self.force_update = False
        self.map_odom: Optional[Pose2D] = None
        self.last_estimate: Optional[Estimate] = None
        self.updates = 0
        self.odom_noise_latest = 1.0      # factor from the latest odometry covariance
        self.odom_noise_peak = 1.0        # largest factor since the last motion update
        self.last_noise_scale = 1.0       # the factor the last motion update used

    # ---------------------------------------------------------------- map and (re)initialisation
    def set_map(self, occupancy_map: OccupancyMap) -> List[str]:
        """Install a map and initialise the filter at the initial pose; returns warnings."""
        warnings: List[str] = []
        self.map = MapModel.from_map(occupancy_map, self.config.laser_likelihood_max_dist)
        self.filter = ParticleFilter.from_config(self.map, self.config, self.rng)
        if self.map.free_cells.size == 0:
            warnings.append("the map has no free cell; global localisation will spread the "
                            "particles over the whole map")
        if self.map.contains(self.initial_mean[0], self.initial_mean[1]):
            self.filter.init_gaussian(self.initial_mean, self.initial_cov)
        else:
            warnings.append(f"initial pose ({self.initial_mean[0]:.2f}, {self.initial_mean[1]:.2f}) "
                            "lies outside the map; starting from a uniform cloud over free space")
            self.filter.init_uniform()
        self.pf_init = False
        if self.pending_pose is not None:
            mean, cov = self.pending_pose
            self.pending_pose = None
            ok, message = self.set_initial_pose(mean, cov)
            if not ok:
                warnings.append(message)
        return warnings

    def set_initial_pose(self, mean: Sequence[float], cov: np.ndarray) -> Tuple[bool, str]:
        """Re-initialise the cloud as N(mean, cov) (map frame); (accepted, message).

        Without a map the pose is kept and applied when the map arrives. A pose off the map or
        not finite is refused (the filter keeps its particles).
        """
        mean = tuple(float(v) for v in mean)
        cov = np.asarray(cov, dtype=float).reshape(3, 3)
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
            return False, f"initial pose {mean} or its covariance is not finite; ignored"
        if self.filter is None:
            self.pending_pose = (mean, cov)
            return True, "no map yet; the initial pose will be applied when the map arrives"
        if not self.map.contains(mean[0], mean[1]):
            return False, (f"initial pose ({mean[0]:.2f}, {mean[1]:.2f}) lies outside the map; ignored")
        self.initial_mean, self.initial_cov = mean, cov
        self.filter.init_gaussian(mean, cov)
        self.pf_init = False
        if self.config.force_update_after_initialpose:
            self.force_update = True
        return True, f"setting pose: {mean[0]:.3f} {mean[1]:.3f} {mean[2]:.3f}"

    def global_localization(self) -> bool:
        """Spread the particles uniformly over free space; False without a map."""
        if self.filter is None:
            return False
        self.filter.init_uniform()
        self.pf_init = False
        return True

    def request_nomotion_update(self) -> None:
        """Update the filter with the next scan even without motion."""
        self.force_update = True

    # ---------------------------------------------------------------- odometry covariance
    def odom_noise_scale(self, var_x: float, var_y: float) -> float:
        """Factor on the motion noise std for odometry x/y pose variances [m²] (1 when off)."""
        cfg = self.config
        if not cfg.use_odom_covariance:
            return 1.0
        ratio = max(var_x, var_y) / cfg.odom_covariance_nominal
        return float(min(cfg.odom_covariance_max_scale, max(1.0, math.sqrt(ratio))))

    def set_odometry_covariance(self, var_x: float, var_y: float) -> bool:
        """The odometry's current x/y pose variances [m²]; False (ignored) unless finite, >= 0."""
        var_x, var_y = float(var_x), float(var_y)
        if not (math.isfinite(var_x) and math.isfinite(var_y) and var_x >= 0.0 and var_y >= 0.0):
            return False
        k = self.odom_noise_scale(var_x, var_y)
        self.odom_noise_latest = k
        self.odom_noise_peak = max(self.odom_noise_peak, k)
        return True

    # ---------------------------------------------------------------- per scan
    def process_scan(self, odom_pose: Sequence[float],
                     scan: Union[LaserData, Callable[[], LaserData]]) -> ScanOutcome:
        """One scan with the odometry pose (odom->base) at its stamp. ``scan`` may be a function
        that makes the LaserData: it is called only when the filter updates (upstream builds its
        LaserData only then), before any state changes, so that an exception it raises (a bad
        scan) leaves the localizer as it was."""
        out = ScanOutcome(map_odom=self.map_odom)
        if self.filter is None:
            return out
        cfg = self.config
        odom_pose = tuple(float(v) for v in odom_pose)
        force_publication = False
        if not self.pf_init:
            do_update = True
        else:
            delta = odometry_delta(self.odom_ref, odom_pose)
            do_update = (abs(delta[0]) > cfg.update_min_d or abs(delta[1]) > cfg.update_min_d
                         or abs(delta[2]) > cfg.update_min_a or self.force_update)
        if do_update and callable(scan):
            scan = scan()
        if not self.pf_init:
            self.odom_ref = odom_pose
            self.pf_init = True
            force_publication = True
            self.resample_count = 0
        else:
            self.force_update = False
            if do_update:
                self.last_noise_scale = self.odom_noise_peak
                self.odom_noise_peak = self.odom_noise_latest
                self.filter.motion_update(delta, self.odom_ref[2], self.last_noise_scale)
        if do_update:
            self.filter.sensor_update(scan)
            self.odom_ref = odom_pose
            self.updates += 1
            out.updated = True
            self.resample_count += 1
            if self.resample_count % cfg.resample_interval == 0:
                self.filter.resample()
                out.resampled = True
        if out.resampled or force_publication:
            est = self.filter.estimate()
            if est.weight > 0.0:
                self.last_estimate = est
                self.map_odom = as_tuple(compose(est.mean, inverse(odom_pose)))
                out.publish_pose = True
                out.estimate = est
        out.map_odom = self.map_odom
        return out

    def pose_in_map(self, odom_pose: Sequence[float]) -> Optional[Pose2D]:
        """The robot's map pose implied by the latest correction and an odometry pose."""
        if self.map_odom is None:
            return None
        return as_tuple(compose(self.map_odom, odom_pose))
