#!/usr/bin/python3
"""Regenerate test/bags/slam_room.bag: a robot driving a loop through the synthetic room.

    /usr/bin/python3 src/diffbot_nav_py/test/make_slam_bag.py [out.bag]

World, path and sensor come from diffbot_nav_py.slam.synthetic (room_world, loop_trajectory):
0.4 m/s, 0.8 rad/s turns in place, scans at 5 Hz from a 240° 121-beam laser mounted upside down
0.1 m ahead of base_link (on /tf_static), 1 cm range noise and NaN drop-outs; odometry with 5 %
noise per step plus a 0.02 rad/m heading drift on /tf (odom -> base_link, 20 Hz) and /odom;
ground truth on base_pose_ground_truth (frame map = the world; odometry starts at the true pose,
so the SLAM map frame coincides with the world). Seeded: the same bag every time.
"""
import math
import sys

import numpy as np
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from diffbot_base.conversions import yaw_to_quaternion
from diffbot_nav_py.slam.scan import laser_geometry
from diffbot_nav_py.slam.synthetic import loop_trajectory, noisy_odometry, room_world, simulate_scans

SCAN_RATE = 5.0
SPEED, TURN = 0.4, 0.8
BEAMS, FOV, MAX_RANGE = 121, math.radians(240), 8.0
LASER_XYZ = (0.1, 0.0, 0.25)
LASER_Q = (1.0, 0.0, 0.0, 0.0)          # roll pi: upside down
START = 10.0                            # s, bag start time


def transform(stamp, parent, child, x, y, yaw, z=0.0, q=None):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
    if q is None:
        t.transform.rotation = yaw_to_quaternion(yaw)
    else:
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
    return t


def main(path):
    rng = np.random.default_rng(7)
    world = room_world()
    truth = loop_trajectory(SPEED / SCAN_RATE, TURN / SCAN_RATE)
    odom = noisy_odometry(truth, 0.05, 0.05, rng, drift=0.02)
    increment = FOV / (BEAMS - 1)
    geometry = laser_geometry(LASER_XYZ, LASER_Q, -FOV / 2, increment, BEAMS)
    ranges = simulate_scans(world, truth, geometry.angles, MAX_RANGE, (geometry.x, geometry.y), 0.01, rng)
    ranges[rng.random(ranges.shape) < 0.03] = np.nan
    dt = 1.0 / SCAN_RATE
    with rosbag.Bag(path, "w", compression=rosbag.Compression.BZ2) as bag:
        t0 = rospy.Time.from_sec(START)
        # latched, as tf2's static broadcaster publishes it: rosbag play then latches it too, so a
        # node that subscribes after the first second (a loaded machine) still gets the laser frame
        static = TFMessage([transform(t0, "base_link", "laser", LASER_XYZ[0], LASER_XYZ[1], 0.0,
                                      LASER_XYZ[2], LASER_Q)])
        bag.write("/tf_static", static, t0,
                  connection_header={"latching": "1", "callerid": "/static_transform_publisher",
                                     "topic": "/tf_static", "type": static._type,
                                     "md5sum": static._md5sum, "message_definition": static._full_text})
        for k in range(len(truth)):
            samples = [(k * dt, odom[k])]
            if k + 1 < len(truth):   # odometry at twice the scan rate: the midpoint of the step
                a, b = odom[k], odom[k + 1]
                mid_yaw = math.atan2(math.sin(a[2]) + math.sin(b[2]), math.cos(a[2]) + math.cos(b[2]))
                samples.append(((k + 0.5) * dt, np.array([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), mid_yaw])))
            for t, (x, y, yaw) in samples:
                stamp = rospy.Time.from_sec(START + t)
                bag.write("/tf", TFMessage([transform(stamp, "odom", "base_link", x, y, yaw)]), stamp)
                msg = Odometry()
                msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, "odom", "base_link"
                msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
                msg.pose.pose.orientation = yaw_to_quaternion(yaw)
                bag.write("/odom", msg, stamp)
            stamp = rospy.Time.from_sec(START + k * dt)
            gt = Odometry()
            gt.header.stamp, gt.header.frame_id, gt.child_frame_id = stamp, "map", "base_link"
            gt.pose.pose.position.x, gt.pose.pose.position.y = truth[k][0], truth[k][1]
            gt.pose.pose.orientation = yaw_to_quaternion(truth[k][2])
            bag.write("/base_pose_ground_truth", gt, stamp)
            scan = LaserScan()
            scan.header.stamp, scan.header.frame_id = stamp + rospy.Duration(0.001), "laser"
            scan.angle_min, scan.angle_max, scan.angle_increment = -FOV / 2, FOV / 2, increment
            scan.scan_time, scan.range_min, scan.range_max = dt, 0.05, MAX_RANGE
            scan.ranges = ranges[k].astype(np.float32).tolist()
            # written a little after its stamp, as a driver does
            bag.write("/scan", scan, stamp + rospy.Duration(0.02))
    print(f"wrote {path}: {len(truth)} scans, {len(truth) * dt:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else __file__.replace("make_slam_bag.py", "bags/slam_room.bag"))
