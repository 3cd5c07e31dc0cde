# depthimage_to_laserscan on the Kinect (thesis §3.2: valid 0.8-4 m, 0.45 m near the limit of
# freenect's depth, useful to about 5 m). use_inf: readings beyond range_max become +Inf so the
# costmap (inf_is_valid) clears along them; invalid pixels stay NaN and never clear.
scan_time: 0.033
range_min: 0.45
range_max: 4.0
output_frame_id: camera_depth_frame
use_inf: true
