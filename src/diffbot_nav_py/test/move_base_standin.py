#!/usr/bin/python3
"""A small kinematic stand-in for the robot in the move_base rostests (the full simulator is
built elsewhere): integrates ``cmd_vel`` (with a 0.5 s watchdog) into ``odom`` + tf
odom -> base_link, publishes tf map -> odom (identity, amcl's part) and base_link -> laser
(0.3 m up), the hand-made map on ``map`` (latched, as map_server) and a LaserScan ray-cast with
diffbot_nav_py.grid.raycast from the map plus optional extra obstacles that are not in the map.

Private params: ~world (room | box), ~x, ~y, ~yaw (start pose), ~obstacles (list of [x, y, half
size] squares seen only by the scan), ~fov (rad, 1.0 ~ a Kinect), ~beams, ~range_max.
Publishes ``base_pose_ground_truth`` (nav_msgs/Odometry in map) and ``standin/collisions``
(std_msgs/Int32: footprint cells ever overlapping a wall or an obstacle).
"""
import math
import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped, Twist
from nav_msgs.msg import MapMetaData, OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Int32

from diffbot_base.geometry import transform_points, yaw_to_quaternion
from diffbot_nav_py import grid
from diffbot_nav_py.grid import GridInfo

RES = 0.05
FOOTPRINT = np.array([[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]])


def make_world(name):
    """Occupancy (int8, 100 wall) of the hand-made worlds, 6 m x 4 m at 0.05 m."""
    w, h = 120, 80
    data = np.zeros((h, w), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    if name == "room":
        data[:52, 60:62] = 100          # a wall from the bottom to y = 2.6 m at x = 3.0 m
    elif name == "box":
        data[10:31, 10] = data[10:31, 30] = 100   # closed 1 m box around (1.0, 1.0)
        data[10, 10:31] = data[30, 10:31] = 100
    return data, GridInfo(RES, w, h)


class StandIn:
    def __init__(self):
        self.data, self.info = make_world(rospy.get_param("~world", "room"))
        self.walls = self.data == 100
        self.seen = self.walls.copy()
        rows, cols = np.mgrid[0:self.info.height, 0:self.info.width]
        cx, cy = self.info.cell_to_world(cols, rows)
        for ox, oy, half in rospy.get_param("~obstacles", []):
            self.seen |= (np.abs(cx - ox) <= half) & (np.abs(cy - oy) <= half)
        self.pose = np.array([rospy.get_param("~x", 1.0), rospy.get_param("~y", 1.0),
                              rospy.get_param("~yaw", 0.0)], dtype=float)
        self.fov = rospy.get_param("~fov", 1.0)
        self.beams = rospy.get_param("~beams", 80)
        self.range_max = rospy.get_param("~range_max", 4.0)
        self.cmd = (0.0, 0.0)
        self.cmd_time = -1e9
        self.collisions = 0
        self.lock = threading.Lock()
        self.tf = tf2_ros.TransformBroadcaster()
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        self.odom_pub = rospy.Publisher("odom", Odometry, queue_size=10)
        self.truth_pub = rospy.Publisher("base_pose_ground_truth", Odometry, queue_size=10)
        self.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)
        self.coll_pub = rospy.Publisher("standin/collisions", Int32, queue_size=1, latch=True)
        self.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        rospy.Subscriber("cmd_vel", Twist, self.on_cmd, queue_size=5)
        self.publish_static()
        self.publish_map()
        self.last = rospy.Time.now()
        rospy.Timer(rospy.Duration(0.02), self.step)
        rospy.Timer(rospy.Duration(0.1), self.scan)

    def publish_static(self):
        out = []
        for parent, child, z in (("map", "odom", 0.0), ("base_link", "laser", 0.3)):
            t = TransformStamped()
            t.header.stamp = rospy.Time.now()
            t.header.frame_id, t.child_frame_id = parent, child
            t.transform.translation.z = z
            t.transform.rotation.w = 1.0
            out.append(t)
        self.static_tf.sendTransform(out)

    def publish_map(self):
        msg = OccupancyGrid()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "map"
        msg.info = MapMetaData(resolution=RES, width=self.info.width, height=self.info.height)
        msg.info.origin.orientation.w = 1.0
        msg.data = self.data.ravel().tolist()
        self.map_pub.publish(msg)

    def on_cmd(self, msg):
        with self.lock:
            self.cmd = (msg.linear.x, msg.angular.z)
            self.cmd_time = rospy.Time.now().to_sec()

    def step(self, _evt):
        now = rospy.Time.now()
        dt = (now - self.last).to_sec()
        self.last = now
        if dt <= 0 or dt > 0.5:
            return
        with self.lock:
            v, w = self.cmd if now.to_sec() - self.cmd_time < 0.5 else (0.0, 0.0)
        x, y, th = self.pose
        nx, ny, nth = x + v * math.cos(th + 0.5 * w * dt) * dt, y + v * math.sin(th + 0.5 * w * dt) * dt, th + w * dt
        fp = transform_points(FOOTPRINT, (nx, ny, nth))
        cols, rows = self.info.world_to_cell(fp[:, 0], fp[:, 1])
        edge = np.concatenate([np.linspace(fp[i], fp[(i + 1) % 4], 8) for i in range(4)])
        ec, er = self.info.world_to_cell(edge[:, 0], edge[:, 1])
        if self.seen[np.clip(er, 0, self.info.height - 1), np.clip(ec, 0, self.info.width - 1)].any():
            self.collisions += 1
            self.coll_pub.publish(Int32(self.collisions))
            v, w = 0.0, 0.0                    # blocked: the robot does not move into it
        else:
            self.pose = np.array([nx, ny, nth])
        qx, qy, qz, qw = yaw_to_quaternion(self.pose[2])
        for frame, pub in (("odom", self.odom_pub), ("map", self.truth_pub)):
            o = Odometry()
            o.header.stamp = now
            o.header.frame_id, o.child_frame_id = frame, "base_link"
            o.pose.pose.position.x, o.pose.pose.position.y = self.pose[0], self.pose[1]
            o.pose.pose.orientation.z, o.pose.pose.orientation.w = qz, qw
            o.twist.twist.linear.x, o.twist.twist.angular.z = v, w
            pub.publish(o)
        t = TransformStamped()
        t.header.stamp = now
        t.header.frame_id, t.child_frame_id = "odom", "base_link"
        t.transform.translation.x, t.transform.translation.y = self.pose[0], self.pose[1]
        t.transform.rotation.z, t.transform.rotation.w = qz, qw
        self.tf.sendTransform(t)

    def scan(self, _evt):
        angles = np.linspace(-self.fov / 2, self.fov / 2, self.beams)
        x, y, th = self.pose
        r = grid.raycast(self.seen, self.info, x, y, th + angles, self.range_max)
        r = np.where(r >= self.range_max, np.inf, r)
        msg = LaserScan()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "laser"
        msg.angle_min, msg.angle_max = float(angles[0]), float(angles[-1])
        msg.angle_increment = float(angles[1] - angles[0])
        msg.range_min, msg.range_max = 0.05, float(self.range_max)
        msg.ranges = r.astype(float).tolist()
        self.scan_pub.publish(msg)


if __name__ == "__main__":
    rospy.init_node("move_base_standin")
    StandIn()
    rospy.spin()
