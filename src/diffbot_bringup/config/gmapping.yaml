# slam_gmapping parameters (diffbot_nav_py/slam_gmapping, drop-in for gmapping's slam_gmapping).
# The thesis (§1.3.4) runs gmapping with its defaults and gives no values of its own. Upstream's
# defaults are tuned for a 180-360° laser; for this robot's Kinect (57°, 4 m) a few are changed,
# each marked "Kinect" below with upstream's value, measured on recorded lobby drives with
# bench/slam_bag_eval.py (docs/slam.md, "Kinect in the lobby").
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
sigma: 0.01            # Kinect (upstream 0.05): a score that falls off within the kernel
kernelSize: 2          # Kinect (upstream 1): with sigma 0.01, a basin of 2 cells
lstep: 0.05
astep: 0.05
iterations: 5
lsigma: 0.075
ogain: 3.0
lskip: 0
minimumScore: 50.0     # Kinect (upstream 0): a match needs ~60 of the 160 beams on mapped walls;
                       # fewer (looking into the open lobby) keep the odometry pose (upstream's
                       # advice for short-range lasers)
# Extension (node default 0 = upstream): pull the scan match towards each particle's odometry
# prediction and reject matches that move it more than priorGate motion-noise stds. The Kinect's
# 57° view often holds a single wall, along which gmapping's matcher slides into mapped cells;
# with these the simulated Kinect tours drift far less (docs/slam.md, "Kinect").
priorWeight: 3.0
priorGate: 3.0

# motion model. Kinect (upstream 0.1 / 0.2 / 0.1 / 0.2): the noise of this base's odometry is
# a few %, and with priorWeight these also set how far a match may move a particle
srr: 0.05
srt: 0.05
str: 0.05
stt: 0.05

# update gating and particles. Kinect (upstream 1.0 / 0.5): linearUpdate 0.5 / angularUpdate
# 0.25, more overlap between the narrow views, halved the trajectory error in simulated tours.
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
