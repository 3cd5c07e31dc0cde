"""Shared set-up of the planning tests: the thesis robot's footprint and local planner parameters."""
import numpy as np

from diffbot_nav_py.costmap.costmap2d import Costmap2D
from diffbot_nav_py.costmap.footprint import pad_footprint
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

FOOTPRINT = pad_footprint(np.array([[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]), 0.01)
THESIS = TrajectoryPlannerConfig(
    max_vel_x=0.15, min_vel_x=-0.15, max_vel_theta=0.25, min_vel_theta=-0.25, min_in_place_vel_theta=0.25,
    escape_vel=-0.1, acc_lim_theta=0.2, acc_lim_x=1.0, acc_lim_y=0.0, yaw_goal_tolerance=0.2,
    xy_goal_tolerance=0.2, sim_time=3.0, vx_samples=20, vtheta_samples=30, holonomic_robot=False,
    meter_scoring=True, dwa=False, pdist_scale=1.0, gdist_scale=0.8, occdist_scale=0.01)


def empty_local(n=100, res=0.05):
    # origin half a cell off so that the robot (0, 0) and the plan along y = 0 sit on cell centres
    return Costmap2D(GridInfo(res, n, n, -n * res / 2 - res / 2, -n * res / 2 - res / 2))
