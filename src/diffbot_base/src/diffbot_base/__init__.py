"""diffbot_base: kinematics, wheel odometry and the hardware link of the diffbot robot."""
