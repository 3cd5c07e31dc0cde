#!/usr/bin/python3
"""rostest client for amcl's interface (live, wall time): the map topic, initialpose, services,
publication rules, map -> odom post-dating, save_pose and bad input.

The robot stands still at TRUE in the test room; this node broadcasts odom -> base_link (a fixed
odometry pose ODOM) and base_link -> laser, publishes the latched map (amcl runs with
use_map_topic) and ray-cast scans at 10 Hz. Test methods run in name order.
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
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import SetMap, SetMapRequest
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Empty

from amcl_fixtures import room_map, simulate_scan

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion
from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.conversions import occupancy_map_to_msg

PKG = "diffbot_nav_py"
TRUE = (2.0, 2.2, 0.3)
ODOM = (0.5, -0.3, 0.2)
ANGLES = np.linspace(-2.0, 2.0, 181)
TOLERANCE = 0.1   # transform_tolerance set in the .test


def wait_for(condition, timeout):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


class AmclInterfaceTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("amcl_interface_test")
        cls.map = room_map()
        cls.lock = threading.Lock()
        cls.poses, cls.clouds, cls.scan_stamps = [], [], []
        cls.mode = "good"
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.tf_pub = tf2_ros.TransformBroadcaster()
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)
        cls.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        cls.init_pub = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=2, latch=True)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, cls.on_pose, queue_size=20)
        rospy.Subscriber("particlecloud", PoseArray, cls.on_cloud, queue_size=20)
        cls.running = True
        cls.thread = threading.Thread(target=cls.feed, daemon=True)
        cls.thread.start()

    @classmethod
    def tearDownClass(cls):
        cls.running = False

    @classmethod
    def on_pose(cls, msg):
        with cls.lock:
            cls.poses.append(msg)

    @classmethod
    def on_cloud(cls, msg):
        with cls.lock:
            cls.clouds.append(msg)

    @classmethod
    def feed(cls):
        rng = np.random.default_rng(0)
        clean = simulate_scan(cls.map, TRUE, ANGLES, 8.0)
        while cls.running and not rospy.is_shutdown():
            now = rospy.Time.now()
            transforms = []
            for parent, child, (x, y, yaw) in (("odom", "base_link", ODOM), ("base_link", "laser", (0.0, 0.0, 0.0))):
                t = TransformStamped()
                t.header.stamp = now
                t.header.frame_id, t.child_frame_id = parent, child
                t.transform.translation.x, t.transform.translation.y = x, y
                t.transform.rotation = yaw_to_quaternion(yaw)
                transforms.append(t)
            cls.tf_pub.sendTransform(transforms)
            scan = LaserScan()
            scan.header.stamp = now
            scan.header.frame_id = "/laser"          # a leading slash, as old drivers send
            scan.angle_min, scan.angle_max = float(ANGLES[0]), float(ANGLES[-1])
            scan.angle_increment = float(ANGLES[1] - ANGLES[0])
            scan.range_min, scan.range_max = 0.05, 8.0
            ranges = clean + 0.01 * rng.standard_normal(clean.shape)
            mode = cls.mode
            if mode == "nan":
                ranges[:] = np.nan
            elif mode == "empty":
                ranges = np.zeros(0)
            elif mode == "badframe":
                scan.header.frame_id = "no_such_laser"
            elif mode == "badrange":
                scan.range_max = 0.0
            scan.ranges = ranges.astype(np.float32).tolist()
            cls.scan_pub.publish(scan)
            with cls.lock:
                cls.scan_stamps.append(now)
            time.sleep(0.1)

    # helpers -------------------------------------------------------------------------------
    def pose_count(self):
        with self.lock:
            return len(self.poses)

    def last_pose(self):
        with self.lock:
            p = self.poses[-1].pose.pose
        return p.position.x, p.position.y, quaternion_to_yaw(p.orientation)

    def assert_near_truth(self, pose, tol_d=0.3, tol_a=0.2):
        # standing still, the cloud gets no motion noise: accuracy is that of the initial samples
        self.assertLess(math.hypot(pose[0] - TRUE[0], pose[1] - TRUE[1]), tol_d, pose)
        self.assertLess(abs(wrap_angle(pose[2] - TRUE[2])), tol_a, pose)

    def nomotion_pose(self):
        # amcl_pose comes with resampling, i.e. every resample_interval-th (2) sensor update
        n = self.pose_count()
        for _ in range(2):
            rospy.ServiceProxy("request_nomotion_update", Empty)()
            if wait_for(lambda: self.pose_count() > n, 1.5):
                return self.last_pose()
        self.fail("no amcl_pose after two request_nomotion_update calls")

    def initial_pose_msg(self, pose, frame="map", var=0.01):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = frame
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
        msg.pose.pose.orientation = yaw_to_quaternion(pose[2])
        cov = [0.0] * 36
        cov[0] = cov[7] = var
        cov[35] = var
        msg.pose.covariance = cov
        return msg

    # tests ---------------------------------------------------------------------------------
    def test_1_survives_scans_before_the_map(self):
        time.sleep(1.0)                                   # scans flow, no map yet
        rospy.wait_for_service("global_localization", 20.0)
        self.assertEqual(self.pose_count(), 0)
        self.map_pub.publish(occupancy_map_to_msg(self.map, "map", rospy.Time.now()))
        self.assertTrue(wait_for(lambda: bool(self.clouds), 20.0), "no particlecloud after the map")

    def test_2_initial_pose_then_first_scan_publishes(self):
        # (the first scan after the map already published a pose at the initial_pose_* params)
        self.init_pub.publish(self.initial_pose_msg((TRUE[0] + 0.15, TRUE[1] - 0.1, TRUE[2] + 0.05)))

        def near():
            if not self.pose_count():
                return False
            x, y, _ = self.last_pose()
            return math.hypot(x - TRUE[0], y - TRUE[1]) < 0.3
        self.assertTrue(wait_for(near, 10.0), "no amcl_pose near the initial pose after initialpose")
        self.assert_near_truth(self.last_pose())

    def test_3_stationary_no_pose_but_map_odom_is_post_dated_on_every_scan(self):
        time.sleep(0.5)
        n = self.pose_count()
        time.sleep(2.0)
        self.assertEqual(self.pose_count(), n, "amcl_pose published while standing still")
        t = self.tf_buffer.lookup_transform("map", "odom", rospy.Time(0)).header.stamp
        with self.lock:
            last_scan = self.scan_stamps[-1]
        # sent for a scan at most ~3 scans old, stamped scan time + transform_tolerance
        self.assertGreater(t.to_sec(), last_scan.to_sec() - 0.35 + TOLERANCE)
        self.assertGreater(t.to_sec(), rospy.Time.now().to_sec() - 0.5)
        # and it puts base_link where amcl_pose says
        tf = self.tf_buffer.lookup_transform("map", "base_link", rospy.Time(0)).transform
        x, y, yaw = self.last_pose()
        self.assertAlmostEqual(tf.translation.x, x, places=2)
        self.assertAlmostEqual(tf.translation.y, y, places=2)

    def test_4_request_nomotion_update(self):
        for _ in range(3):
            pose = self.nomotion_pose()
        self.assert_near_truth(pose, 0.25, 0.15)

    def test_5_bad_scans_are_survived(self):
        for mode in ("nan", "empty", "badframe", "badrange"):
            self.__class__.mode = mode
            time.sleep(0.6)
        self.__class__.mode = "good"
        time.sleep(0.3)
        self.assert_near_truth(self.nomotion_pose(), 0.25, 0.15)

    def test_6_initial_poses_in_another_frame_or_off_the_map_are_ignored(self):
        self.init_pub.publish(self.initial_pose_msg((6.0, 4.0, 0.0), frame="odom"))
        time.sleep(0.5)
        self.init_pub.publish(self.initial_pose_msg((60.0, 40.0, 0.0)))
        time.sleep(0.5)
        self.assert_near_truth(self.nomotion_pose(), 0.25, 0.15)

    def test_7_save_pose_writes_the_initial_pose_params(self):
        self.assertTrue(wait_for(lambda: rospy.has_param("/amcl/initial_pose_x") and
                                 abs(rospy.get_param("/amcl/initial_pose_x") - TRUE[0]) < 0.15, 6.0))
        self.assertLess(abs(rospy.get_param("/amcl/initial_pose_y") - TRUE[1]), 0.15)
        self.assertLess(abs(wrap_angle(rospy.get_param("/amcl/initial_pose_a") - TRUE[2])), 0.1)
        self.assertLess(rospy.get_param("/amcl/initial_cov_xx"), 0.1)

    def test_8_global_localization_spreads_the_cloud(self):
        n = len(self.clouds)
        rospy.ServiceProxy("global_localization", Empty)()
        self.assertTrue(wait_for(lambda: len(self.clouds) > n, 5.0))
        with self.lock:
            cloud = self.clouds[-1]
        xs = [p.position.x for p in cloud.poses]
        self.assertEqual(len(xs), 5000)
        self.assertGreater(max(xs) - min(xs), 8.0)

    def test_9_set_map_with_an_initial_pose(self):
        req = SetMapRequest()
        req.map = occupancy_map_to_msg(self.map, "map", rospy.Time.now())
        req.initial_pose = self.initial_pose_msg(TRUE)
        self.assertTrue(rospy.ServiceProxy("set_map", SetMap)(req).success)
        self.assert_near_truth(self.nomotion_pose(), 0.25, 0.15)


if __name__ == "__main__":
    rostest.rosrun(PKG, "amcl_interface_test", AmclInterfaceTest)
