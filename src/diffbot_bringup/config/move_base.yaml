# move_base's own parameters. The thesis sets none, so these are upstream's runtime defaults
# (navstack.md §9), except controller_frequency: 10 Hz leaves the pure-Python controller
# (about 10 ms per cycle at the thesis sampling on a quiet machine, see docs/move_base.md)
# room on the robot laptop.
base_global_planner: navfn/NavfnROS
base_local_planner: base_local_planner/TrajectoryPlannerROS
controller_frequency: 10.0
planner_frequency: 0.0
planner_patience: 5.0
controller_patience: 15.0
max_planning_retries: -1
oscillation_timeout: 0.0
oscillation_distance: 0.5
recovery_behavior_enabled: true
clearing_rotation_allowed: true
conservative_reset_dist: 3.0
shutdown_costmaps: false
NavfnROS:
  allow_unknown: true
  default_tolerance: 0.0
  visualize_potential: false
