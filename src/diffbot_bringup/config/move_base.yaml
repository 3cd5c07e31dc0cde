# move_base's own parameters. The thesis sets none, so these are upstream's runtime defaults
# (move_base's C++ defaults, wiki.ros.org/move_base), except:
# - controller_frequency: 10 Hz leaves the pure-Python controller (about 10 ms per cycle at the
#   thesis sampling on a quiet machine, see docs/move_base.md) room on the robot laptop.
# - planner_frequency 1 Hz (upstream default 0: plan only on a new goal or a controller failure):
#   a person who steps onto the plan (experiment 3) is then planned around as soon as the global
#   costmap has seen them. With 0 the local planner kept 'legal' trajectories that did not move
#   the robot, 0.2 m from the person, for 170 s (e2e_obstacle.test, 03:20-03:50).
# - oscillation_timeout 20 s / oscillation_distance 0.2 m (upstream 0 = off / 0.5): a robot that has
#   not moved 0.2 m in 20 s runs the recoveries. 20 s > the slowest legitimate stand-still, the
#   in-place turn to the goal yaw: 180 deg at the thesis's max_vel_theta 0.25 rad/s with
#   acc_lim_theta 0.2 rad/s^2 takes about 14 s.
base_global_planner: navfn/NavfnROS
base_local_planner: base_local_planner/TrajectoryPlannerROS
controller_frequency: 10.0
planner_frequency: 1.0
planner_patience: 5.0
controller_patience: 15.0
max_planning_retries: -1
oscillation_timeout: 20.0
oscillation_distance: 0.2
recovery_behavior_enabled: true
clearing_rotation_allowed: true
conservative_reset_dist: 3.0
shutdown_costmaps: false
NavfnROS:
  allow_unknown: true
  default_tolerance: 0.0
  visualize_potential: false
