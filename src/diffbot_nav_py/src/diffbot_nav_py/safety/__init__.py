"""Safety layer between the planner and the base: collision monitor and velocity smoother (no rospy)."""
