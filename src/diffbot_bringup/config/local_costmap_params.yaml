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
