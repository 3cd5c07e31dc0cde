# Quicker in-place rotation and planning patience for the recovery test.
planner_patience: 2.0
TrajectoryPlannerROS:
  max_vel_theta: 1.5
  min_in_place_vel_theta: 1.0
  acc_lim_theta: 3.0
