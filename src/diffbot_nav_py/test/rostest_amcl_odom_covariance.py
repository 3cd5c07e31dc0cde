#!/usr/bin/python3
"""rostest client for amcl's use_odom_covariance (diffbot extension; live, wall time).

This node moves the odometry forward in 0.25 m jumps every 0.5 s (tf odom -> base_link; each
filter update then covers exactly one jump, whatever the load), publishes nav_msgs/Odometry
on `odom` with a chosen x/y pose variance, the latched map, and blind scans (every beam at
range_max: the laser model weighs nothing, so only the motion model shapes the cloud). Each
phase re-initialises the cloud with a tight initialpose and takes the particlecloud after the
same number of filter updates; with base_controller's slip covariance (x1000 the nominal
variance) the cloud must be about max_scale (10) times wider than with the nominal one.
"""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan

from amcl_fixtures import room_map

from diffbot_base.conversions import yaw_to_quaternion
from diffbot_nav_py.conversions import occupancy_map_to_msg

PKG = "diffbot_nav_py"
START = (1.0, 2.0, 0.0)
STEP, PERIOD = 0.25, 0.5  # [m], [s] odometry jumps (update_min_d 0.2: one update per jump)
ALPHA2 = 0.005         # odom_alpha2 in the .test: rotation noise from translation
UPDATES = 6            # clouds taken after the re-initialisation
NOMINAL, SLIP = 1e-3, 1.0


def wait_for(condition, timeout):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def spread(msg):
    """(std x, std y, circular std of yaw) of a PoseArray."""
    p = np.array([(q.position.x, q.position.y, 2.0 * math.atan2(q.orientation.z, q.orientation.w))
                  for q in msg.poses])
    r = np.hypot(np.cos(p[:, 2]).mean(), np.sin(p[:, 2]).mean())
    return p[:, 0].std(), p[:, 1].std(), math.sqrt(-2.0 * math.log(min(r, 1.0)))


class AmclOdomCovarianceTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("amcl_odom_covariance_test")
        cls.lock = threading.Lock()
        cls.clouds = []
        cls.variance = NOMINAL
        cls.tf_pub = tf2_ros.TransformBroadcaster()
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)
        cls.odom_pub = rospy.Publisher("odom", Odometry, queue_size=5)
        cls.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        cls.init_pub = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=2)
        rospy.Subscriber("particlecloud", PoseArray, cls.on_cloud, queue_size=50)
        cls.running = True
        threading.Thread(target=cls.feed, daemon=True).start()

    @classmethod
    def tearDownClass(cls):
        cls.running = False

    @classmethod
    def on_cloud(cls, msg):
        with cls.lock:
            cls.clouds.append(msg)

    @classmethod
    def feed(cls):
        t0 = time.time()
        while cls.running and not rospy.is_shutdown():
            now = rospy.Time.now()
            x = STEP * math.floor((time.time() - t0) / PERIOD)
            transforms = []
            for parent, child, px in (("odom", "base_link", x), ("base_link", "laser", 0.0)):
                tf = TransformStamped()
                tf.header.stamp = now
                tf.header.frame_id, tf.child_frame_id = parent, child
                tf.transform.translation.x = px
                tf.transform.rotation = yaw_to_quaternion(0.0)
                transforms.append(tf)
            cls.tf_pub.sendTransform(transforms)
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id, odom.child_frame_id = now, "odom", "base_link"
            odom.pose.pose.position.x = x
            odom.pose.pose.orientation = yaw_to_quaternion(0.0)
            cov = [0.0] * 36
            cov[0] = cov[7] = cls.variance
            cov[14] = cov[21] = cov[28] = 1e6
            cov[35] = 1e3                       # base_controller's yaw variance while moving
            odom.pose.covariance = cov
            cls.odom_pub.publish(odom)
            scan = LaserScan()
            scan.header.stamp, scan.header.frame_id = now, "laser"
            scan.angle_min, scan.angle_max, scan.angle_increment = -0.5, 0.5, 0.01
            scan.range_min, scan.range_max = 0.05, 8.0
            scan.ranges = [8.0] * 101           # max range everywhere: no information
            cls.scan_pub.publish(scan)
            time.sleep(0.1)

    def cloud_count(self):
        with self.lock:
            return len(self.clouds)

    def drive_phase(self, variance):
        """Spread of the cloud UPDATES clouds after a tight re-initialisation at START."""
        type(self).variance = variance
        time.sleep(0.5)                         # odometry messages with the new covariance flow
        n = self.cloud_count()
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"             # stamp 0: no odometric correction
        msg.pose.pose.position.x, msg.pose.pose.position.y = START[0], START[1]
        msg.pose.pose.orientation = yaw_to_quaternion(START[2])
        cov = [0.0] * 36
        cov[0] = cov[7] = cov[35] = 1e-8
        msg.pose.covariance = cov
        self.init_pub.publish(msg)

        def reinitialised():              # the forced cloud of the initialpose: all at START
            with self.lock:
                for i in range(n, len(self.clouds)):
                    if spread(self.clouds[i])[0] < 1e-3 and abs(self.clouds[i].poses[0].position.x - START[0]) < 0.01:
                        self.start_index = i
                        return True
            return False
        self.assertTrue(wait_for(reinitialised, 15.0), "no particlecloud after initialpose")
        self.assertTrue(wait_for(lambda: self.cloud_count() > self.start_index + UPDATES, 30.0),
                        "amcl did not update while the odometry moved")
        with self.lock:
            return spread(self.clouds[self.start_index + UPDATES])

    def test_slip_covariance_spreads_the_cloud(self):
        self.map_pub.publish(occupancy_map_to_msg(room_map(), "map", rospy.Time.now()))
        self.assertTrue(wait_for(lambda: self.cloud_count() > 0, 30.0), "no particlecloud after the map")
        nominal = self.drive_phase(NOMINAL)
        slipping = self.drive_phase(SLIP)
        rospy.loginfo("cloud spread (std x, y, yaw) nominal %s, slip %s", np.round(nominal, 4),
                      np.round(slipping, 4))
        self.assertGreater(nominal[0], 0.0)
        # straight jumps: yaw variance = 2 alpha2 (k STEP)^2 per update, k = 1 or the bound 10
        # (unbounded it would be sqrt(1000) = 31.6)
        expected = math.sqrt(2.0 * ALPHA2 * (UPDATES - 1)) * STEP
        self.assertAlmostEqual(nominal[2], expected, delta=0.25 * expected)
        self.assertAlmostEqual(slipping[2], 10.0 * expected, delta=2.5 * expected)
        self.assertGreater(slipping[0], 5.0 * nominal[0], (nominal, slipping))
        self.assertGreater(slipping[1], 5.0 * nominal[1], (nominal, slipping))

if __name__ == "__main__":
    rostest.rosrun(PKG, "amcl_odom_covariance_test", AmclOdomCovarianceTest)
