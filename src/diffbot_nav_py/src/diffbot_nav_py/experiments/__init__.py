"""The thesis's chapter-4 experiments: recording, evaluation, report (library parts: no rospy)."""
