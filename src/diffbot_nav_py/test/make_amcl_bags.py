#!/usr/bin/python3
"""Regenerate the amcl rostest data (seeded, deterministic): the room map and two small bags.

    /usr/bin/python3 src/diffbot_nav_py/test/make_amcl_bags.py

Writes into test/amcl_data/: room.pgm + room.yaml (map_saver format, from amcl_fixtures.room_map)
and two bz2-compressed bags of a simulated drive (amcl_fixtures.simulate_drive):
- loop.bag: the loop through the room, starting at (1.0, 2.2, 0);
- spin_loop.bag: a full turn on the spot, then the same loop (for global localisation).
Topics: /scan (sensor_msgs/LaserScan, Kinect-like: 57 deg, 160 beams, 0.45-4 m, NaN outside,
frame camera_depth_frame, 10 Hz), /tf (odom -> base_link from noisy wheel odometry and
base_link -> camera_depth_frame, 20 Hz) and /base_pose_ground_truth (nav_msgs/Odometry in the
map frame, 10 Hz). Bag time starts at BAG_START seconds.
"""
import math
import os
import sys

import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
for lib in ("diffbot_nav_py", "diffbot_base"):
    sys.path.insert(0, os.path.join(HERE, "..", "..", lib, "src"))

import amcl_fixtures as F  # noqa: E402
from diffbot_base.conversions import yaw_to_quaternion  # noqa: E402
from diffbot_nav_py.mapio import save_map  # noqa: E402

BAG_START = 100.0
LASER_HEIGHT = 0.30
OUT = os.path.join(HERE, "amcl_data")


def transform(stamp, parent, child, x, y, yaw, z=0.0):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
    t.transform.rotation = yaw_to_quaternion(yaw)
    return t


def write_bag(path, drive):
    angles = F.kinect_angles()
    scan_rows = {int(i): k for k, i in enumerate(drive["scan_index"])}
    with rosbag.Bag(path, "w", compression="bz2") as bag:
        for i, t in enumerate(drive["t"]):
            stamp = rospy.Time.from_sec(BAG_START + float(t))
            ox, oy, oyaw = drive["odom"][i]
            bag.write("/tf", TFMessage([transform(stamp, "odom", "base_link", ox, oy, oyaw),
                                        transform(stamp, "base_link", "camera_depth_frame",
                                                  F.LASER_OFFSET[0], F.LASER_OFFSET[1], 0.0,
                                                  LASER_HEIGHT)]), stamp)
            k = scan_rows.get(i)
            if k is None:
                continue
            scan = LaserScan()
            scan.header.stamp = stamp
            scan.header.frame_id = "camera_depth_frame"
            scan.angle_min, scan.angle_max = float(angles[0]), float(angles[-1])
            scan.angle_increment = float(angles[1] - angles[0])
            scan.scan_time = 1.0 / F.SCAN_RATE
            scan.range_min, scan.range_max = F.KINECT_RANGE
            scan.ranges = drive["ranges"][k].astype("float32").tolist()
            bag.write("/scan", scan, stamp)
            truth = Odometry()
            truth.header.stamp = stamp
            truth.header.frame_id = "map"
            truth.child_frame_id = "base_link"
            x, y, yaw = drive["truth"][i]
            truth.pose.pose.position.x, truth.pose.pose.position.y = float(x), float(y)
            truth.pose.pose.orientation = yaw_to_quaternion(float(yaw))
            bag.write("/base_pose_ground_truth", truth, stamp)
    print(f"{path}: {drive['t'][-1]:.1f} s, {os.path.getsize(path) / 1024:.0f} KiB")


def main():
    os.makedirs(OUT, exist_ok=True)
    pgm, yaml_path = save_map(F.room_map(), os.path.join(OUT, "room"))
    print(pgm, yaml_path)
    write_bag(os.path.join(OUT, "loop.bag"), F.simulate_drive(F.LOOP, seed=1, lead_in=2.0))
    write_bag(os.path.join(OUT, "spin_loop.bag"), F.simulate_drive(F.SPIN_LOOP, seed=2, lead_in=2.0))


if __name__ == "__main__":
    main()
