"""gmapping's parameters with upstream names and runtime defaults (navstack.md §4).

The names are gmapping's own (camelCase included) so that an upstream launch file or yaml works
unchanged. Sentinels: ``maxRange`` < 0 means "the first scan's range_max - 0.01", ``maxUrange``
< 0 means "= maxRange", ``tf_delay`` < 0 means "= transform_publish_period" (upstream's
behaviour when the parameter is unset).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GmappingConfig:
    # frames (node only)
    base_frame: str = "base_link"
    odom_frame: str = "odom"
    map_frame: str = "map"
    # node timing
    throttle_scans: int = 1               # use every n-th scan, >= 1
    map_update_interval: float = 5.0      # s between map rebuilds/publications, > 0
    transform_publish_period: float = 0.05  # s between map->odom broadcasts, 0 disables
    tf_delay: float = -1.0                # s the map->odom stamp is post-dated; < 0: = period
    # laser
    maxRange: float = -1.0                # m, readings beyond are ignored; < 0: scan range_max - 0.01
    maxUrange: float = -1.0               # m, readings beyond only clear, up to here; < 0: = maxRange
    # scan matcher
    sigma: float = 0.05                   # score kernel: exp(-d^2 / sigma), d [m], > 0
    kernelSize: int = 1                   # cells searched around each endpoint, >= 0
    lstep: float = 0.05                   # m, initial translational hill-climbing step, > 0
    astep: float = 0.05                   # rad, initial rotational step, > 0
    iterations: int = 5                   # step-halving refinements, >= 1
    lsigma: float = 0.075                 # likelihood: -d^2 / lsigma per beam, > 0
    ogain: float = 3.0                    # weight smoothing: w = exp((l - lmax) / (ogain N)), > 0
    lskip: int = 0                        # use every (lskip+1)-th beam for matching, >= 0
    minimumScore: float = 0.0             # below this score the odometry pose is kept, >= 0
    # motion model (standard deviations as fractions of the motion)
    srr: float = 0.1                      # translation noise from translation
    srt: float = 0.2                      # translation noise from rotation [m/rad]
    str: float = 0.1                      # rotation noise from translation [rad/m]
    stt: float = 0.2                      # rotation noise from rotation
    # update gating
    linearUpdate: float = 1.0             # m travelled before a scan is processed, >= 0
    angularUpdate: float = 0.5            # rad turned before a scan is processed, >= 0
    temporalUpdate: float = -1.0          # s after which a scan is processed anyway; < 0 off
    resampleThreshold: float = 0.5        # resample when Neff / N < this, in (0, 1]
    particles: int = 30                   # >= 1
    # map
    xmin: float = -100.0                  # m, initial map bounds (the map grows beyond them)
    ymin: float = -100.0
    xmax: float = 100.0
    ymax: float = 100.0
    delta: float = 0.05                   # m/cell, > 0
    occ_thresh: float = 0.25              # hits/visits above which a cell is occupied, in (0, 1)
    # accepted for compatibility; upstream's likelihood sampling around the match (unused there too)
    llsamplerange: float = 0.01
    llsamplestep: float = 0.01
    lasamplerange: float = 0.005
    lasamplestep: float = 0.005
    # extensions (defaults = upstream behaviour)
    seed: int = -1                        # RNG seed of the particle noise; < 0 from the OS
    priorWeight: float = 0.0              # scan matcher's pull towards the odometry pose, in
    #                                       beams per (deviation / motion-noise std)^2 / 2; 0: off
    priorGate: float = 3.0                # with priorWeight > 0: a match moving a particle more than
    #                                       this many motion-noise stds is rejected; 0: no gate

    def __post_init__(self) -> None:
        def need(ok: bool, name: str, what: str) -> None:
            if not ok:
                raise ValueError(f"parameter '{name}' must be {what}, got {getattr(self, name)!r}")
        need(self.throttle_scans >= 1, "throttle_scans", ">= 1")
        need(self.map_update_interval > 0, "map_update_interval", "> 0")
        need(self.transform_publish_period >= 0, "transform_publish_period", ">= 0")
        need(self.sigma > 0, "sigma", "> 0")
        need(self.kernelSize >= 0, "kernelSize", ">= 0")
        need(self.lstep > 0, "lstep", "> 0")
        need(self.astep > 0, "astep", "> 0")
        need(self.iterations >= 1, "iterations", ">= 1")
        need(self.lsigma > 0, "lsigma", "> 0")
        need(self.ogain > 0, "ogain", "> 0")
        need(self.lskip >= 0, "lskip", ">= 0")
        need(self.minimumScore >= 0, "minimumScore", ">= 0")
        need(self.priorWeight >= 0, "priorWeight", ">= 0")
        need(self.priorGate >= 0, "priorGate", ">= 0")
        for name in ("srr", "srt", "str", "stt"):
            need(getattr(self, name) >= 0, name, ">= 0")
        need(self.linearUpdate >= 0, "linearUpdate", ">= 0")
        need(self.angularUpdate >= 0, "angularUpdate", ">= 0")
        need(0 < self.resampleThreshold <= 1, "resampleThreshold", "in (0, 1]")
        need(self.particles >= 1, "particles", ">= 1")
        need(self.xmax > self.xmin, "xmax", "> xmin")
        need(self.ymax > self.ymin, "ymax", "> ymin")
        need(self.delta > 0, "delta", "> 0")
        need(0 < self.occ_thresh < 1, "occ_thresh", "in (0, 1)")
        for name in ("base_frame", "odom_frame", "map_frame"):
            object.__setattr__(self, name, getattr(self, name).lstrip("/"))
            need(bool(getattr(self, name)), name, "a non-empty frame id")

    @property
    def effective_tf_delay(self) -> float:
        """Post-dating of map->odom [s] (upstream: tf_delay defaults to transform_publish_period)."""
        return self.transform_publish_period if self.tf_delay < 0 else self.tf_delay

    def ranges_for(self, scan_range_max: float) -> tuple:
        """(maxRange, maxUrange) [m] for a laser whose range_max is ``scan_range_max``."""
        max_range = self.maxRange if self.maxRange > 0 else scan_range_max - 0.01
        max_urange = self.maxUrange if self.maxUrange > 0 else max_range
        return max_range, min(max_urange, max_range)
