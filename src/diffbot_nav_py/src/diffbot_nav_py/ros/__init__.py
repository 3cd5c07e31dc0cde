"""ROS node adapters of diffbot_nav_py (the only modules here that import rospy)."""
