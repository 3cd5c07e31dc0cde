"""slam_karto's parameters with upstream names and defaults (slam_karto node + open_karto Mapper).

Names are the ROS parameter names of slam_karto (ros-perception/slam_karto), which forwards the
Mapper ones to open_karto under snake_case; defaults are open_karto's Mapper defaults (angles in
radians, variances in m² as upstream: ``loop_match_maximum_variance_coarse`` = 0.4²,
``distance_variance_penalty`` = 0.3², ``angle_variance_penalty`` = (20°)²). Extensions (marked)
keep upstream behaviour at their defaults or configure what upstream hard-codes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from diffbot_base.params import check_ranges, frame_field, ranged


@dataclass(frozen=True)
class KartoConfig:
    # node (slam_karto)
    base_frame: str = frame_field("base_link")
    odom_frame: str = frame_field("odom")
    map_frame: str = frame_field("map")
    throttle_scans: int = ranged(1, ge=1)                  # use every n-th scan
    map_update_interval: float = ranged(5.0, gt=0)         # s between map renderings/publications
    resolution: float = ranged(0.05, gt=0)                 # m/cell of the published map
    delta: float = -1.0                                    # slam_karto's alias of resolution; > 0 wins
    transform_publish_period: float = ranged(0.05, ge=0)   # s between map->odom broadcasts; 0 off
    # Mapper: scan gating and buffers
    use_scan_matching: bool = True
    use_scan_barycenter: bool = True                       # travel measured at the scan barycentre
    minimum_travel_distance: float = ranged(0.2, ge=0)     # m between graph nodes
    minimum_travel_heading: float = ranged(math.radians(10), ge=0)  # rad between graph nodes
    scan_buffer_size: int = ranged(70, ge=1)               # scans in the running (sequential) submap
    scan_buffer_maximum_scan_distance: float = ranged(20.0, gt=0)  # m, running submap extent
    link_match_minimum_response_fine: float = ranged(0.8, ge=0, le=1)  # near-chain links accepted above
    link_scan_maximum_distance: float = ranged(10.0, gt=0)  # m, near-chain search radius
    # Mapper: loop closure
    do_loop_closing: bool = True
    loop_search_maximum_distance: float = ranged(4.0, gt=0)  # m, old scans considered for a loop
    loop_match_minimum_chain_size: int = ranged(10, ge=1)    # consecutive old scans needed
    loop_match_maximum_variance_coarse: float = ranged(0.16, gt=0)  # m², coarse match accepted below
    loop_match_minimum_response_coarse: float = ranged(0.8, ge=0, le=1)
    loop_match_minimum_response_fine: float = ranged(0.8, ge=0, le=1)
    # Mapper: correlative matcher, sequential (correlation_*) and loop (loop_search_space_*)
    correlation_search_space_dimension: float = ranged(0.3, gt=0)   # m, side of the searched square
    correlation_search_space_resolution: float = ranged(0.01, gt=0)  # m/cell of the matching grid
    correlation_search_space_smear_deviation: float = ranged(0.03, gt=0)  # m, smear of the hits
    loop_search_space_dimension: float = ranged(8.0, gt=0)
    loop_search_space_resolution: float = ranged(0.05, gt=0)
    loop_search_space_smear_deviation: float = ranged(0.03, gt=0)
    distance_variance_penalty: float = ranged(0.09, gt=0)   # m², pull of the odometry (see matcher)
    angle_variance_penalty: float = ranged(math.radians(20) ** 2, gt=0)  # rad²
    fine_search_angle_offset: float = ranged(math.radians(0.2), gt=0)   # rad, refinement step
    coarse_search_angle_offset: float = ranged(math.radians(20), gt=0)  # rad, ± heading searched
    coarse_angle_resolution: float = ranged(math.radians(2), gt=0)      # rad, heading step
    minimum_angle_penalty: float = ranged(0.9, ge=0, le=1)
    minimum_distance_penalty: float = ranged(0.5, ge=0, le=1)
    use_response_expansion: bool = False                   # accepted; the search never widens
    # extensions
    range_threshold: float = ranged(12.0, gt=0)            # m, readings beyond are not used (laser)
    occupancy_threshold: float = ranged(0.1, gt=0, lt=1)   # hits/visits above which a cell is occupied
    min_pass_through: int = ranged(2, ge=1)                # visits before a cell is known
    odom_translation_noise: float = ranged(0.05, ge=0)     # std per m of an odometry step's xy (+ 1 cm)
    odom_rotation_noise: float = ranged(0.05, ge=0)        # std per rad of its yaw (+ 0.005 rad)
    loop_query_distance: float = ranged(0.0, ge=0)        # m of trail matched for a loop; 0: the scan alone (upstream)
    loop_edge_gate: float = ranged(5.0, gt=0)              # whitened residual above which a loop edge is dropped
    sequential_match_gate: float = ranged(11.34, gt=0)     # squared Mahalanobis distance (chi² 3 dof, 99 %) above
                                                           # which a sequential match is not fused (mapper)

    def __post_init__(self) -> None:
        check_ranges(self)

    @property
    def effective_tf_delay(self) -> float:
        """map→odom is stamped now (slam_karto has no tf_delay)."""
        return 0.0

    @property
    def map_resolution(self) -> float:
        return self.delta if self.delta > 0 else self.resolution
