# slam_karto (diffbot_nav_py.slam.karto) for the Kinect fake laser (57°, 0.45-4 m, 160 beams).
# Names and defaults: ROS 1 slam_karto / open_karto's Mapper (docs/slam.md, "slam_karto").
# Values that differ from upstream say why.
base_frame: base_link
odom_frame: odom
map_frame: map
throttle_scans: 1
map_update_interval: 5.0
resolution: 0.05
transform_publish_period: 0.05
use_scan_matching: true
minimum_travel_distance: 0.2
minimum_travel_heading: 0.1745
scan_buffer_size: 70                     # upstream; 20 was flushed by one turn in place (36 nodes)
scan_buffer_maximum_scan_distance: 20.0  # upstream
link_match_minimum_response_fine: 0.8
do_loop_closing: true
loop_search_maximum_distance: 4.0
loop_match_minimum_chain_size: 10
loop_match_maximum_variance_coarse: 0.16
loop_match_minimum_response_coarse: 0.35  # as upstream slam_karto's mapper_params.yaml; the variance gate guards
loop_match_minimum_response_fine: 0.6      # upstream yaml 0.45: a 57° view needs more agreement
correlation_search_space_dimension: 0.3
correlation_search_space_resolution: 0.02   # upstream 0.01: a quarter of the cells, 1 cm after refinement
correlation_search_space_smear_deviation: 0.03
loop_search_space_dimension: 8.0
loop_search_space_resolution: 0.05
loop_search_space_smear_deviation: 0.03
coarse_search_angle_offset: 0.349
coarse_angle_resolution: 0.0349
fine_search_angle_offset: 0.00349
range_threshold: 4.0                     # the Kinect's useful depth
loop_query_distance: 3.0               # extension: match the last 3 m of scans for a loop (upstream: the scan alone)
sequential_match_gate: 11.34             # extension (upstream takes every match): chi² 3 dof, 99 %
