# Thesis §1.3.1, unchanged.
TrajectoryPlannerROS:
  max_vel_x: 0.15
  min_vel_x: -0.15
  max_vel_y: 0.0
  min_vel_y: 0.0
  max_vel_theta: 0.25
  min_vel_theta: -0.25
  min_in_place_vel_theta: 0.25
  escape_vel: -0.1
  acc_lim_theta: 0.2
  acc_lim_x: 1.0
  acc_lim_y: 0.0
  yaw_goal_tolerance: 0.2
  xy_goal_tolerance: 0.2
  sim_time: 3.0
  vx_samples: 20
  vtheta_samples: 30
  holonomic_robot: false
  meter_scoring: true
  dwa: false
  pdist_scale: 1.0
  gdist_scale: 0.8
  occdist_scale: 0.01
  publish_cost_grid_pc: true
  # not in the thesis (our extension, default false): the local planner's path/goal wavefronts
  # also avoid walls of the global costmap that the narrow Kinect has not seen yet, so the robot
  # does not stall in front of a door when the local goal lies behind a wall corner
  wavefront_global_obstacles: true
  # not in the thesis (our extension, default hops = upstream): goal distance = back to the plan
  # and along it, so that following a curving or diagonal plan is progress (with thesis's
  # pdist_scale 1.0 > gdist_scale 0.8 and 4-connected hops the robot can stand still on it)
  goal_distance_metric: plan
  # not in the thesis (our extension, default true = upstream): back up only onto floor the local
  # costmap has observed. The Kinect looks forward only; with min_vel_x -0.15 upstream may reverse
  # metres into a wall it never saw (docs/move_base.md)
  blind_reverse: false
