"""Parameters of the amcl node: upstream names and runtime defaults (reference/navstack.md §3).

Defaults are the C++ node's ``param()`` defaults (its dynamic_reconfigure first callback is
ignored, so these are what a user gets), not the wiki's where the two differ
(``recovery_alpha_slow``/``recovery_alpha_fast`` are 0.001/0.1 in the code, 0/0 on the wiki).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

LASER_MODELS = ("beam", "likelihood_field", "likelihood_field_prob")
ODOM_MODELS = ("diff", "omni", "diff-corrected", "omni-corrected")


@dataclass(frozen=True)
class AmclConfig:
    """Private parameters of ``amcl``; units in the comments, ranges checked in __post_init__."""

    # filter
    min_particles: int = 100              # lower bound of the KLD sample count, >= 1
    max_particles: int = 5000             # upper bound (also the size after initialisation)
    kld_err: float = 0.01                 # KLD bound epsilon, > 0
    kld_z: float = 0.99                   # used directly as the normal quantile z (as upstream)
    update_min_d: float = 0.2             # [m] per-axis odometric motion that triggers an update
    update_min_a: float = math.pi / 6.0   # [rad] rotation that triggers an update
    resample_interval: int = 2            # sensor updates between resamplings, >= 1
    selective_resampling: bool = False    # resample only when N_eff < N / 2
    recovery_alpha_slow: float = 0.001    # augmented MCL long-term average rate, 0 = off
    recovery_alpha_fast: float = 0.1      # augmented MCL short-term average rate, 0 = off
    transform_tolerance: float = 0.1      # [s] map->odom is stamped scan stamp + this
    gui_publish_rate: float = -1.0        # [Hz] particlecloud rate limit; <= 0: every update
    save_pose_rate: float = 0.5           # [Hz] writing ~initial_pose_* back; <= 0: never
    use_map_topic: bool = False           # subscribe to `map` instead of calling static_map
    first_map_only: bool = False          # ignore maps after the first one
    tf_broadcast: bool = True             # broadcast map->odom
    force_update_after_initialpose: bool = False
    force_update_after_set_map: bool = False
    # initial pose (map frame) and its covariance
    initial_pose_x: float = 0.0           # [m]
    initial_pose_y: float = 0.0           # [m]
    initial_pose_a: float = 0.0           # [rad]
    initial_cov_xx: float = 0.5 * 0.5     # [m^2]
    initial_cov_yy: float = 0.5 * 0.5     # [m^2]
    initial_cov_aa: float = (math.pi / 12.0) ** 2  # [rad^2]
    # laser model
    laser_min_range: float = -1.0         # [m]; <= 0: use the scan's range_min
    laser_max_range: float = -1.0         # [m]; <= 0: use the scan's range_max
    laser_max_beams: int = 30             # beams used per scan, >= 2
    laser_model_type: str = "likelihood_field"  # beam | likelihood_field | likelihood_field_prob
    laser_z_hit: float = 0.95
    laser_z_short: float = 0.1
    laser_z_max: float = 0.05
    laser_z_rand: float = 0.05
    laser_sigma_hit: float = 0.2          # [m], > 0
    laser_lambda_short: float = 0.1       # [1/m], > 0
    laser_likelihood_max_dist: float = 2.0  # [m] distance-field cap, > 0
    do_beamskip: bool = False             # likelihood_field_prob only
    beam_skip_distance: float = 0.5       # [m]
    beam_skip_threshold: float = 0.3      # share of particles that must agree with a beam
    beam_skip_error_threshold: float = 0.9  # share of skipped beams that means "lost"
    # odometry model
    odom_model_type: str = "diff"         # diff | omni | diff-corrected | omni-corrected
    odom_alpha1: float = 0.2              # rotation noise from rotation
    odom_alpha2: float = 0.2              # rotation noise from translation
    odom_alpha3: float = 0.2              # translation noise from translation
    odom_alpha4: float = 0.2              # translation noise from rotation
    odom_alpha5: float = 0.2              # strafe noise from translation (omni models)
    # frames
    odom_frame_id: str = "odom"
    base_frame_id: str = "base_link"
    global_frame_id: str = "map"
    # diagnostics (upstream names)
    std_warn_level_x: float = 0.2         # [m]
    std_warn_level_y: float = 0.2         # [m]
    std_warn_level_yaw: float = 0.1       # [rad]
    # diffbot extras (new names; the defaults are upstream behaviour)
    seed: int = -1                        # random seed for the filter; < 0: from OS entropy
    tf_timeout: float = 0.25              # [s] wait for odom->base at the scan stamp
    laser_likelihood_exponent: float = 1.0  # weights *= p^exponent: < 1 tempers an over-sharp
                                          # model (e.g. likelihood_field_prob with many beams)
    laser_free_space_weight: float = 0.0  # likelihood_field: max-range beams count too, with this
                                          # weight: free along the ray as far as the sensor saw
                                          # (docs/amcl.md); 0 = upstream (skipped), >= 0
    publish_cluster_covariance: bool = False  # amcl_pose covariance of the heaviest cluster
                                          # instead of the whole set (upstream: whole set)
    restore_defaults: bool = False        # dynamic_reconfigure flag of upstream; accepted, no effect
    # diffbot extension: trust the odometry as much as it says (base_controller inflates its
    # covariance on wheel slip); the motion noise standard deviations are multiplied by
    # clamp(sqrt(max(var_x, var_y) / odom_covariance_nominal), 1, odom_covariance_max_scale)
    use_odom_covariance: bool = False     # subscribe to `odom` (nav_msgs/Odometry) for pose.covariance
    odom_covariance_nominal: float = 1e-3  # [m^2] x/y variance at which the alphas apply as given
                                          # (base_controller's value while moving), > 0
    odom_covariance_max_scale: float = 10.0  # upper bound of the factor on the noise std, >= 1

    def __post_init__(self) -> None:
        def bad(name: str, what: str) -> ValueError:
            return ValueError(f"parameter '{name}' must be {what}, got {getattr(self, name)!r}")

        if self.min_particles < 1:
            raise bad("min_particles", ">= 1")
        if self.max_particles < 1:
            raise bad("max_particles", ">= 1")
        if self.min_particles > self.max_particles:
            # upstream: "min_particles greater than max_particles ... set to be equal"
            object.__setattr__(self, "max_particles", self.min_particles)
        for name in ("kld_err", "laser_sigma_hit", "laser_likelihood_exponent", "laser_lambda_short", "laser_likelihood_max_dist"):
            if not getattr(self, name) > 0:
                raise bad(name, "> 0")
        for name in ("update_min_d", "update_min_a", "transform_tolerance", "tf_timeout",
                     "initial_cov_xx", "initial_cov_yy", "initial_cov_aa",
                     "laser_z_hit", "laser_z_short", "laser_z_max", "laser_z_rand",
                     "odom_alpha1", "odom_alpha2", "odom_alpha3", "odom_alpha4", "odom_alpha5",
                     "beam_skip_distance", "laser_free_space_weight"):
            if not getattr(self, name) >= 0:
                raise bad(name, ">= 0")
        for name in ("recovery_alpha_slow", "recovery_alpha_fast", "beam_skip_threshold",
                     "beam_skip_error_threshold"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise bad(name, "in [0, 1]")
        if not self.odom_covariance_nominal > 0:
            raise bad("odom_covariance_nominal", "> 0")
        if not self.odom_covariance_max_scale >= 1.0:
            raise bad("odom_covariance_max_scale", ">= 1")
        if self.resample_interval < 1:
            raise bad("resample_interval", ">= 1")
        if self.laser_max_beams < 2:
            raise bad("laser_max_beams", ">= 2")
        if self.laser_model_type not in LASER_MODELS:
            raise bad("laser_model_type", " or ".join(LASER_MODELS))
        if self.odom_model_type not in ODOM_MODELS:
            raise bad("odom_model_type", " or ".join(ODOM_MODELS))
        for name in ("odom_frame_id", "base_frame_id", "global_frame_id"):
            frame = getattr(self, name).strip("/")
            if not frame:
                raise bad(name, "a frame id")
            object.__setattr__(self, name, frame)

    @property
    def alphas(self):
        """(alpha1, ..., alpha5) of the odometry model."""
        return (self.odom_alpha1, self.odom_alpha2, self.odom_alpha3, self.odom_alpha4,
                self.odom_alpha5)
