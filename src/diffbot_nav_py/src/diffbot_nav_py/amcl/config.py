"""Parameters of the amcl node: upstream names and the runtime defaults of amcl_node.cpp.

Defaults are the C++ node's ``param()`` defaults (its dynamic_reconfigure first callback is
ignored, so these are what a user gets), not the wiki's where the two differ
(``recovery_alpha_slow``/``recovery_alpha_fast`` are 0.001/0.1 in the code, 0/0 on the wiki).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from diffbot_base.params import check_ranges, frame_field, ranged

LASER_MODELS = ("beam", "likelihood_field", "likelihood_field_prob")
ODOM_MODELS = ("diff", "omni", "diff-corrected", "omni-corrected")


@dataclass(frozen=True)
class AmclConfig:
    """Private parameters of ``amcl``; units in the comments, ranges on the fields."""

    # filter
    min_particles: int = ranged(100, ge=1)  # lower bound of the KLD sample count
    max_particles: int = ranged(5000, ge=1)  # upper bound (also the size after initialisation)
    kld_err: float = ranged(0.01, gt=0)   # KLD bound epsilon
    kld_z: float = 0.99                   # used directly as the normal quantile z (as upstream)
    update_min_d: float = ranged(0.2, ge=0)  # [m] per-axis odometric motion that triggers an update
    update_min_a: float = ranged(math.pi / 6.0, ge=0)  # [rad] rotation that triggers an update
    resample_interval: int = ranged(2, ge=1)  # sensor updates between resamplings
    selective_resampling: bool = False    # resample only when N_eff < N / 2
    recovery_alpha_slow: float = ranged(0.001, ge=0, le=1)  # augmented MCL long-term rate, 0 = off
    recovery_alpha_fast: float = ranged(0.1, ge=0, le=1)  # augmented MCL short-term rate, 0 = off
    transform_tolerance: float = ranged(0.1, ge=0)  # [s] map->odom is stamped scan stamp + this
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
    initial_cov_xx: float = ranged(0.5 * 0.5, ge=0)  # [m^2]
    initial_cov_yy: float = ranged(0.5 * 0.5, ge=0)  # [m^2]
    initial_cov_aa: float = ranged((math.pi / 12.0) ** 2, ge=0)  # [rad^2]
    # laser model
    laser_min_range: float = -1.0         # [m]; <= 0: use the scan's range_min
    laser_max_range: float = -1.0         # [m]; <= 0: use the scan's range_max
    laser_max_beams: int = ranged(30, ge=2)  # beams used per scan
    laser_model_type: str = ranged("likelihood_field", choices=LASER_MODELS)
    laser_z_hit: float = ranged(0.95, ge=0)
    laser_z_short: float = ranged(0.1, ge=0)
    laser_z_max: float = ranged(0.05, ge=0)
    laser_z_rand: float = ranged(0.05, ge=0)
    laser_sigma_hit: float = ranged(0.2, gt=0)  # [m]
    laser_lambda_short: float = ranged(0.1, gt=0)  # [1/m]
    laser_likelihood_max_dist: float = ranged(2.0, gt=0)  # [m] distance-field cap
    do_beamskip: bool = False             # likelihood_field_prob only
    beam_skip_distance: float = ranged(0.5, ge=0)  # [m]
    beam_skip_threshold: float = ranged(0.3, ge=0, le=1)  # share of particles that must agree with a beam
    beam_skip_error_threshold: float = ranged(0.9, ge=0, le=1)  # share of skipped beams that means "lost"
    # odometry model
    odom_model_type: str = ranged("diff", choices=ODOM_MODELS)
    odom_alpha1: float = ranged(0.2, ge=0)  # rotation noise from rotation
    odom_alpha2: float = ranged(0.2, ge=0)  # rotation noise from translation
    odom_alpha3: float = ranged(0.2, ge=0)  # translation noise from translation
    odom_alpha4: float = ranged(0.2, ge=0)  # translation noise from rotation
    odom_alpha5: float = ranged(0.2, ge=0)  # strafe noise from translation (omni models)
    # frames
    odom_frame_id: str = frame_field("odom")
    base_frame_id: str = frame_field("base_link")
    global_frame_id: str = frame_field("map")
    # diagnostics (upstream names)
    std_warn_level_x: float = 0.2         # [m]
    std_warn_level_y: float = 0.2         # [m]
    std_warn_level_yaw: float = 0.1       # [rad]
    # diffbot extras (new names; the defaults are upstream behaviour)
    seed: int = -1                        # random seed for the filter; < 0: from OS entropy
    tf_timeout: float = ranged(0.25, ge=0)  # [s] wait for odom->base at the scan stamp
    laser_likelihood_exponent: float = ranged(1.0, gt=0)  # weights *= p^exponent: < 1 tempers
                                          # an over-sharp model (e.g. likelihood_field_prob with
                                          # many beams)
    laser_free_space_weight: float = ranged(0.0, ge=0)  # likelihood_field: max-range beams count
                                          # too, with this weight: free along the ray as far as
                                          # the sensor saw (docs/amcl.md); 0 = upstream (skipped)
    publish_cluster_covariance: bool = False  # amcl_pose covariance of the heaviest cluster
                                          # instead of the whole set (upstream: whole set)
    restore_defaults: bool = False        # dynamic_reconfigure flag of upstream; accepted, no effect
    # diffbot extension: trust the odometry as much as it says (base_controller inflates its
    # covariance on wheel slip); the motion noise standard deviations are multiplied by
    # clamp(sqrt(max(var_x, var_y) / odom_covariance_nominal), 1, odom_covariance_max_scale)
    use_odom_covariance: bool = False     # subscribe to `odom` (nav_msgs/Odometry) for pose.covariance
    odom_covariance_nominal: float = ranged(1e-3, gt=0)  # [m^2] x/y variance at which the alphas
                                          # apply as given (base_controller's value while moving)
    odom_covariance_max_scale: float = ranged(10.0, ge=1)  # upper bound of the factor on the noise std

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.min_particles > self.max_particles:
            # upstream: "min_particles greater than max_particles ... set to be equal"
            object.__setattr__(self, "max_particles", self.min_particles)

    @property
    def alphas(self):
        """(alpha1, ..., alpha5) of the odometry model."""
        return (self.odom_alpha1, self.odom_alpha2, self.odom_alpha3, self.odom_alpha4,
                self.odom_alpha5)
