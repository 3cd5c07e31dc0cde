"""``~TrajectoryPlannerROS/`` parameters of the local planner (base_local_planner), no ROS.

Shared by :mod:`.trajectory` (sampling, simulation, scoring), :mod:`.local_planner` (goal
handling) and :mod:`.config` (move_base's namespace, which also hands in controller_frequency).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List

from diffbot_base.params import check_ranges, param_error, ranged


@dataclass(frozen=True)
class TrajectoryPlannerConfig:
    """``~TrajectoryPlannerROS/`` parameters, runtime defaults (the .cfg values, applied upstream)."""

    acc_lim_x: float = ranged(2.5, gt=0)   # m/s²
    acc_lim_y: float = 2.5                 # m/s²
    acc_lim_theta: float = ranged(3.2, gt=0)   # rad/s²
    max_vel_x: float = 0.55                # m/s
    min_vel_x: float = 0.0                 # m/s
    max_vel_y: float = 0.0                 # accepted (TrajectoryPlanner strafes only via y_vels)
    min_vel_y: float = 0.0
    max_vel_theta: float = 1.0             # rad/s
    min_vel_theta: float = -1.0            # rad/s
    min_in_place_vel_theta: float = 0.4    # rad/s
    escape_vel: float = -0.1               # m/s, backing up when nothing is legal
    holonomic_robot: bool = True           # must be false for a differential drive
    y_vels: str = "-0.3,-0.1,0.1,0.3"      # strafe samples (holonomic only)
    yaw_goal_tolerance: float = 0.05       # rad
    xy_goal_tolerance: float = 0.10        # m
    latch_xy_goal_tolerance: bool = False
    sim_time: float = ranged(1.7, gt=0)    # s
    sim_granularity: float = ranged(0.025, gt=0)           # m between simulated poses
    angular_sim_granularity: float = ranged(0.025, gt=0)   # rad between simulated poses
    vx_samples: int = ranged(20, ge=1)
    vtheta_samples: int = ranged(20, ge=1)
    controller_frequency: float = ranged(20.0, gt=0)   # Hz (also looked up in move_base's namespace)
    meter_scoring: bool = False
    pdist_scale: float = 0.6               # path_distance_bias
    gdist_scale: float = 0.8               # goal_distance_bias
    occdist_scale: float = 0.01
    heading_lookahead: float = 0.325       # m
    heading_scoring: bool = False
    heading_scoring_timestep: float = 0.1  # s
    dwa: bool = False
    simple_attractor: bool = False
    oscillation_reset_dist: float = 0.05   # m
    escape_reset_dist: float = 0.10        # m
    escape_reset_theta: float = math.pi / 2  # rad
    prune_plan: bool = True
    trans_stopped_velocity: float = 0.01   # m/s ("stopped" at the goal)
    rot_stopped_velocity: float = 0.01     # rad/s
    publish_cost_grid_pc: bool = False     # accepted; the cost cloud is not published
    # extra (not upstream): path/goal wavefronts also avoid the global costmap's obstacles, so that
    # walls the sensor has not seen yet (a narrow Kinect) do not look passable to the local goal
    wavefront_global_obstacles: bool = False
    # extra (not upstream): "hops" (upstream's 4-connected distance to the local goal) or "plan"
    # (back to the nearest plan cell, then along the plan)
    goal_distance_metric: str = ranged("hops", choices=("hops", "plan"))
    # extra (not upstream, default true = upstream): false refuses rollouts that back up (vx < 0,
    # escape included) with the footprint onto cells the local costmap's obstacle layer has never
    # observed. A forward-looking sensor (the Kinect) never sees behind the robot: with thesis's
    # negative min_vel_x upstream may choose to reverse metres into a wall it never saw. The
    # collision monitor's parameter of the same name does the same check on the commands.
    blind_reverse: bool = True

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.max_vel_x >= self.min_vel_x:
            raise param_error("max_vel_x", ">= 'min_vel_x'", self.max_vel_x)
        if not self.max_vel_theta >= self.min_vel_theta:
            raise param_error("max_vel_theta", ">= 'min_vel_theta'", self.max_vel_theta)

    @property
    def strafe_samples(self) -> List[float]:
        try:
            return [float(v) for v in self.y_vels.split(",") if v.strip()]
        except ValueError:
            raise ValueError(f"y_vels must be comma-separated numbers, got {self.y_vels!r}")
