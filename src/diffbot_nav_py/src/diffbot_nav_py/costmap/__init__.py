"""Layered costmaps (the costmap_2d replacement): library, no rospy."""
