# collision_monitor (docs/safety.md): zones from the thesis footprint (SPEC §1).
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
