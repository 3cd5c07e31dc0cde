"""gmapping's parameters with upstream names and runtime defaults (wiki.ros.org/gmapping).

The names are gmapping's own (camelCase included) so that an upstream launch file or yaml works
unchanged. Sentinels: ``maxRange`` < 0 means "the first scan's range_max - 0.01", ``maxUrange``
< 0 means "= maxRange", ``tf_delay`` < 0 means "= transform_publish_period" (upstream's
behaviour when the parameter is unset).
"""
from __future__ import annotations

from dataclasses import dataclass

from diffbot_base.params import check_ranges, frame_field, param_error, ranged


@dataclass(frozen=True)
class GmappingConfig:
    # frames (node only)
    base_frame: str = frame_field("base_link")
    odom_frame: str = frame_field("odom")
    map_frame: str = frame_field("map")
    # node timing
    throttle_scans: int = ranged(1, ge=1)  # use every n-th scan
    map_update_interval: float = ranged(5.0, gt=0)  # s between map rebuilds/publications
    transform_publish_period: float = ranged(0.05, ge=0)  # s between map->odom broadcasts, 0 disables
    tf_delay: float = -1.0                # s the map->odom stamp is post-dated; < 0: = period
    # laser
    maxRange: float = -1.0                # m, readings beyond are ignored; < 0: scan range_max - 0.01
    maxUrange: float = -1.0               # m, readings beyond only clear, up to here; < 0: = maxRange
    # scan matcher
    sigma: float = ranged(0.05, gt=0)     # score kernel: exp(-d^2 / sigma), d [m]
    kernelSize: int = ranged(1, ge=0)     # cells searched around each endpoint
    lstep: float = ranged(0.05, gt=0)     # m, initial translational hill-climbing step
    astep: float = ranged(0.05, gt=0)     # rad, initial rotational step
    iterations: int = ranged(5, ge=1)     # step-halving refinements
    lsigma: float = ranged(0.075, gt=0)   # likelihood: -d^2 / lsigma per beam
    ogain: float = ranged(3.0, gt=0)      # weight smoothing: w = exp((l - lmax) / (ogain N))
    lskip: int = ranged(0, ge=0)          # use every (lskip+1)-th beam for matching
    minimumScore: float = ranged(0.0, ge=0)  # below this score the odometry pose is kept
    # motion model (standard deviations as fractions of the motion)
    srr: float = ranged(0.1, ge=0)        # translation noise from translation
    srt: float = ranged(0.2, ge=0)        # translation noise from rotation [m/rad]
    str: float = ranged(0.1, ge=0)        # rotation noise from translation [rad/m]
    stt: float = ranged(0.2, ge=0)        # rotation noise from rotation
    # update gating
    linearUpdate: float = ranged(1.0, ge=0)   # m travelled before a scan is processed
    angularUpdate: float = ranged(0.5, ge=0)  # rad turned before a scan is processed
    temporalUpdate: float = -1.0          # s after which a scan is processed anyway; < 0 off
    resampleThreshold: float = ranged(0.5, gt=0, le=1)  # resample when Neff / N < this
    particles: int = ranged(30, ge=1)
    # map
    xmin: float = -100.0                  # m, initial map bounds (the map grows beyond them)
    ymin: float = -100.0
    xmax: float = 100.0
    ymax: float = 100.0
    delta: float = ranged(0.05, gt=0)     # m/cell
    occ_thresh: float = ranged(0.25, gt=0, lt=1)  # hits/visits above which a cell is occupied
    # accepted for compatibility; upstream's likelihood sampling around the match (unused there too)
    llsamplerange: float = 0.01
    llsamplestep: float = 0.01
    lasamplerange: float = 0.005
    lasamplestep: float = 0.005
    # extensions (defaults = upstream behaviour)
    seed: int = -1                        # RNG seed of the particle noise; < 0 from the OS
    priorWeight: float = ranged(0.0, ge=0)  # scan matcher's pull towards the odometry pose, in
    #                                       beams per (deviation / motion-noise std)^2 / 2; 0: off
    priorGate: float = ranged(3.0, ge=0)  # with priorWeight > 0: a match moving a particle more than
    #                                       this many motion-noise stds is rejected; 0: no gate

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.xmax > self.xmin:
            raise param_error("xmax", "> 'xmin'", self.xmax)
        if not self.ymax > self.ymin:
            raise param_error("ymax", "> 'ymin'", self.ymax)

    @property
    def effective_tf_delay(self) -> float:
        """Post-dating of map->odom [s] (upstream: tf_delay defaults to transform_publish_period)."""
        return self.transform_publish_period if self.tf_delay < 0 else self.tf_delay

    def ranges_for(self, scan_range_max: float) -> tuple:
        """(maxRange, maxUrange) [m] for a laser whose range_max is ``scan_range_max``."""
        max_range = self.maxRange if self.maxRange > 0 else scan_range_max - 0.01
        max_urange = self.maxUrange if self.maxUrange > 0 else max_range
        return max_range, min(max_urange, max_range)
