# Thesis §1.3.1. The thesis's origin_x/origin_y 992.0 mean nothing for a rolling
# window (the window follows the robot) and are left out.
local_costmap:
  global_frame: odom
  robot_base_frame: base_link
  update_frequency: 5.0
  publish_frequency: 5.0
  static_map: false
  rolling_window: true
  width: 10.0
  height: 10.0
  resolution: 0.05
  transform_tolerance: 0.5
  # not in the thesis (upstream default true): the local costmap keeps the marks under the
  # footprint. It lives in the odometry frame, where a mark cannot come under the robot unless the
  # robot touches the obstacle (or odometry counts wheels spinning against it); clearing it then
  # erased the box the robot stood against, and the Kinect, blind within 0.45 m, never saw it
  # again, so the planner pushed on (docs/move_base.md, "Pressed against an obstacle"). The
  # global costmap (map frame, where amcl's corrections move the robot over marks) keeps
  # upstream's clearing.
  obstacle_layer:
    footprint_clearing_enabled: false
