"""diffbot_nav_py: pure-Python navigation stack (map server, SLAM, AMCL, move_base) for diffbot."""
