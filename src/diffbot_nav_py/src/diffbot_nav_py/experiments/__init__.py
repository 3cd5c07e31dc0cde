"""The thesis experiments (SPEC §7): recording, evaluation and the report (library parts: no rospy)."""
