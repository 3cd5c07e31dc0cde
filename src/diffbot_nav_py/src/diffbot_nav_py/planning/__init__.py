"""Global (navfn-like) and local (trajectory rollout / DWA) planners and recoveries: library, no rospy."""
