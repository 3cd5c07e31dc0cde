"""Adaptive Monte Carlo localisation (the amcl replacement): library, no rospy."""
