# Thesis §1.3.1: loaded into both move_base/global_costmap and move_base/local_costmap
# (upstream's pre-Hydro flat style: static_map/map_type/observation_sources make the layers
# static_layer, obstacle_layer and inflation_layer).
footprint: [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]
obstacle_range: 1.5
raytrace_range: 3.0
observation_sources: scan
scan: {data_type: LaserScan, topic: scan, marking: true, clearing: true, min_obstacle_height: 0.1,
       inf_is_valid: true}   # +Inf = nothing within range: clears (depthimage_to_laserscan use_inf)
map_type: costmap
# not in the thesis: costmap_2d's defaults, written out (inflation follows costmap_2d's formula:
# cost = 252·exp(-cost_scaling_factor·(d - inscribed_radius)))
inflation_radius: 0.55
cost_scaling_factor: 10.0
# not in the thesis (ours, default 0 = upstream): each mark also makes the 0.2 m behind it along
# its beam lethal, unless the same scan saw through there (docs/move_base.md, choice 20). The
# Kinect sees only the faces turned towards it; without this the robot clipped the unseen back of
# a board in a narrow gap (bench/obstacle_battery.py, docs/history/2026-12-25-obstacle-battery.md).
# 0.2 m: deeper shadows reach past the far side of a person or a small box (0.4 m put 11-17 % of
# the lethal cells of costmap_test_room_kinect.test more than a cell from any obstacle)
shadow_depth: 0.2
