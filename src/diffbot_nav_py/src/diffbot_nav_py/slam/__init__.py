"""Rao-Blackwellised particle filter SLAM (the slam_gmapping replacement): library, no rospy."""
