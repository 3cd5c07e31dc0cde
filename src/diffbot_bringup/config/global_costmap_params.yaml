# Thesis §1.3.1. The thesis's robot_base_frame "/ngatalie_base" is a typo for the
# robot's base frame: base_link.
global_costmap:
  global_frame: map
  robot_base_frame: base_link
  update_frequency: 2.0
  static_map: true
  # not in the thesis (upstream default 0 = never): publish for RViz
  publish_frequency: 1.0
