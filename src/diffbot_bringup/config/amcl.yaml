# amcl (diffbot_nav_py, drop-in for amcl) tuned for the thesis robot: Kinect fake laser
# (57 deg field of view, reliable 0.45-4 m, NaN outside), slow differential drive, 0.05 m maps.
# Parameters not listed keep upstream amcl's runtime defaults (docs/amcl.md).
min_particles: 500
max_particles: 5000
kld_err: 0.05
kld_z: 0.99
update_min_d: 0.1            # [m] per axis; the Kinect sees little, so update often
update_min_a: 0.15           # [rad]
resample_interval: 1
transform_tolerance: 0.2     # [s] Wi-Fi between the Pi (odometry) and the laptop (amcl)
# augmented MCL off (upstream's code defaults are 0.001 / 0.1): through the Kinect's 57 deg view
# a wall or a corner looks alike in many places, so the random poses it injects whenever the
# scan likelihood dips (a person steps in, the view faces an open area) often out-score the
# true pose; in our lobby runs the estimate jumped 10 m within 12 s of a known start.
# Global localisation is the global_localization service; a kidnapped robot needs these on
# (the kidnapping rostest sets 0.001 / 0.1).
recovery_alpha_slow: 0.0
recovery_alpha_fast: 0.0
gui_publish_rate: 10.0
save_pose_rate: 0.5
use_map_topic: false
first_map_only: false
laser_min_range: 0.45
laser_max_range: 4.0         # the Kinect's depth is unreliable beyond ~4 m
laser_max_beams: 60          # a narrow view: more beams than upstream's 30
laser_model_type: likelihood_field   # flat (1 + sum pz^3): robust global localisation with a narrow view
# our extension (0 = upstream): max-range (+Inf) beams count as free-space evidence. Looking down
# the lobby most Kinect beams read +Inf; without them global localisation settled on look-alike
# places metres away (docs/amcl.md, "Extension: free space")
laser_free_space_weight: 3.0
laser_z_hit: 0.95
laser_z_short: 0.1
laser_z_max: 0.05
laser_z_rand: 0.05
laser_sigma_hit: 0.15
laser_lambda_short: 0.1
laser_likelihood_max_dist: 2.0
odom_model_type: diff-corrected   # the textbook noise model (the legacy "diff" mixes units)
odom_alpha1: 0.05            # rotation noise from rotation
odom_alpha2: 0.02            # rotation noise from translation
odom_alpha3: 0.02            # translation noise from translation
odom_alpha4: 0.02            # translation noise from rotation
odom_alpha5: 0.0             # omni models only
odom_frame_id: odom
base_frame_id: base_link
global_frame_id: map
tf_broadcast: true
# diffbot extension (not in upstream amcl): follow the odometry's own covariance. base_controller
# publishes x/y variance 1e-3 m^2 while moving and inflates it x1000 when wheels and gyro disagree
# (slip, use_imu); amcl then multiplies its motion noise std by sqrt(var / 1e-3), at most 10x, so
# the cloud spreads instead of trusting bad odometry. Subscribes to `odom` (remap if needed).
use_odom_covariance: true
odom_covariance_nominal: 0.001    # [m^2]
odom_covariance_max_scale: 10.0
