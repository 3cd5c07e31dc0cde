# slam_gmapping parameters (diffbot_nav_py/slam_gmapping, drop-in for gmapping's slam_gmapping).
# The thesis (§1.3.4) runs gmapping with its defaults and gives no values of its own, so every
# gmapping value here is upstream's runtime default (navstack.md §4), listed to be tuned in one
# place. Beyond upstream, one extension is switched on for this robot: priorWeight (below).
base_frame: base_link
odom_frame: odom
map_frame: map

throttle_scans: 1              # use every scan
map_update_interval: 5.0       # s between map publications
transform_publish_period: 0.05 # s between map -> odom broadcasts (tf_delay defaults to this)

# laser: maxRange / maxUrange default to the scan's range_max - 0.01 when unset (upstream);
# with the Kinect's depthimage_to_laserscan that is its range_max.
# maxRange: 4.99
# maxUrange: 4.99

# scan matcher
sigma: 0.05
kernelSize: 1
lstep: 0.05
astep: 0.05
iterations: 5
lsigma: 0.075
ogain: 3.0
lskip: 0
minimumScore: 0.0
# Extension (node default 0 = upstream): pull the scan match towards each particle's odometry
# prediction and reject matches that move it more than priorGate motion-noise stds. The Kinect's
# 57° view often holds a single wall, along which gmapping's matcher slides into mapped cells;
# with these the simulated Kinect tours drift far less (docs/slam.md, "Kinect").
priorWeight: 1.0
priorGate: 3.0

# motion model
srr: 0.1
srt: 0.2
str: 0.1
stt: 0.2

# update gating and particles. For the Kinect, linearUpdate 0.5 / angularUpdate 0.25 (more
# overlap between the narrow views) halved the trajectory error in the simulated tours
# (docs/slam.md); upstream's values are kept here.
linearUpdate: 0.5
angularUpdate: 0.25
temporalUpdate: -1.0
resampleThreshold: 0.5
particles: 30

# map: initial bounds (the map grows beyond them), resolution, occupancy threshold.
# A smaller area makes each map message smaller (4000 x 4000 cells at these defaults).
# initial map area: upstream's 200 x 200 m (4000 x 4000 cells) made move_base's global
# costmap on the saved map too slow to plan; 20 x 20 m here, and the map grows when the robot
# goes beyond it
xmin: -10.0
ymin: -10.0
xmax: 10.0
ymax: 10.0
delta: 0.05
occ_thresh: 0.25

# likelihood sampling (accepted for compatibility, unused as in upstream)
llsamplerange: 0.01
llsamplestep: 0.01
lasamplerange: 0.005
lasamplestep: 0.005
