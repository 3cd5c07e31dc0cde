# velocity_smoother (docs/safety.md): the thesis robot's limits (thesis §3.1: 0.5 m/s, 1 m/s²).
smoothing_frequency: 20.0
max_velocity: [0.5, 2.0]
min_velocity: [-0.5, -2.0]
max_accel: [1.0, 3.0]
max_decel: [-1.0, -3.0]
max_jerk: [5.0, 15.0]
deadband_velocity: [0.0, 0.0]
velocity_timeout: 1.0
