# Faster limits than the thesis (0.15 m/s, 0.25 rad/s) so that the rostests stay short.
TrajectoryPlannerROS:
  max_vel_x: 0.4
  max_vel_theta: 1.0
  min_vel_theta: -1.0
  min_in_place_vel_theta: 0.5
  acc_lim_theta: 2.0
