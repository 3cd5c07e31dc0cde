# base_controller (diffbot_base) — the thesis program's values, with the corrected behaviour.
publish_rate: 10.0
publish_tf: true
linear_scale_positive: 1.0
linear_scale_negative: 1.0
angular_scale_positive: 1.0
angular_scale_negative: 1.0
angular_scale_accel: 1.0     # declared by the thesis, has no effect
alpha: 0.0                   # only used with use_imu: heading = alpha*wheels + (1-alpha)*gyro
use_imu: false
odom_frame: odom
base_frame: base_link
wheel_diameter: 0.1
track_width: 0.23
max_rpm: 120.0
rpm_timeout: 0.5
