"""Simulated world, robot and sensors: library, no rospy."""
