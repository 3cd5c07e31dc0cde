# collision_monitor (docs/safety.md): zones from the thesis footprint (0.30 x 0.25 m).
footprint: [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]
stop_margin: 0.05
slowdown_margin: 0.25
slowdown_ratio: 0.4
time_before_collision: 1.5
simulation_time_step: 0.1
min_points: 2
source_timeout: 0.5
cmd_vel_timeout: 0.5
base_frame_id: base_link
# not in Nav2: guards against a sensor that cannot see (docs/safety.md, docs/faults-sensing.md)
max_nan_fraction: 0.9      # a scan with more NaN beams is blind: no data, the robot stops
near_memory_range: 1.0     # [m] keep near points the Kinect loses in its 0.45 m dead zone
near_memory_time: 30.0     # [s] ... and points out of view for this long (passing a person takes 5-15 s)
inf_is_valid: true         # seen floor (blind_reverse false): +Inf = nothing within range, as costmap_common_params
odom_frame_id: odom
