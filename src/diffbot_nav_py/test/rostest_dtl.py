#!/usr/bin/python3
"""rostest client for depthimage_to_laserscan: publishes hand-made depth images, checks scans."""
import math
import threading
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image, LaserScan

from diffbot_nav_py.ros.depth_image import array_to_image, camera_info

W, H, FX, CX, CY = 64, 48, 50.0, 31.5, 23.5


class DepthImageToLaserScanTest(unittest.TestCase):
    def setUp(self):
        rospy.init_node("dtl_test", anonymous=True)
        self.scans = []
        self.lock = threading.Lock()
        self.image_pub = rospy.Publisher("camera/depth/image_raw", Image, queue_size=20)
        self.info_pub = rospy.Publisher("camera/depth/camera_info", CameraInfo, queue_size=20)
        rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=50)
        deadline = rospy.Time.now() + rospy.Duration(20.0)
        # lazy node: it subscribes to the image only once we subscribe to scan
        while (self.image_pub.get_num_connections() == 0
               or self.info_pub.get_num_connections() == 0) and rospy.Time.now() < deadline:
            rospy.sleep(0.05)

    def on_scan(self, msg):
        with self.lock:
            self.scans.append(msg)

    def publish(self, depth_mm, stamp):
        self.info_pub.publish(camera_info(W, H, FX, FX, CX, CY, stamp, "camera_depth_optical_frame"))
        self.image_pub.publish(array_to_image(depth_mm, "16UC1", stamp, "camera_depth_optical_frame"))

    def test_scans(self):
        self.assertGreater(self.image_pub.get_num_connections(), 0, "node never subscribed")
        depth = np.full((H, W), 2000, np.uint16)     # a flat wall 2 m ahead
        depth[:, :8] = 0                               # invalid on the left edge
        depth[:, 60:] = 6000                           # beyond range_max on the right edge
        stamps = []
        for i in range(10):
            stamp = rospy.Time.now()
            stamps.append(stamp)
            self.publish(depth, stamp)
            rospy.sleep(1.0 / 30.0)
        deadline = rospy.Time.now() + rospy.Duration(5.0)
        while len(self.scans) < 10 and rospy.Time.now() < deadline:
            rospy.sleep(0.05)
        rospy.sleep(0.3)
        with self.lock:
            scans = list(self.scans)
        # one scan per image, stamped like it; under load the node's queue of 1 may drop an image
        got = [s.header.stamp for s in scans]
        self.assertGreaterEqual(len(scans), 7)
        self.assertTrue(all(t in stamps for t in got) and got == sorted(got), "scans not stamped as their images")
        scan = scans[-1]
        self.assertEqual(scan.header.frame_id, "camera_depth_frame")
        self.assertEqual(len(scan.ranges), W)
        self.assertAlmostEqual(scan.angle_max, math.atan(CX / FX), places=6)
        self.assertAlmostEqual(scan.angle_min, -math.atan((W - 1 - CX) / FX), places=6)
        self.assertAlmostEqual(scan.range_max, 4.0, places=6)
        ranges = np.array(scan.ranges)
        # the wall is seen at 2 m / cos(bearing) (to within half a bin of bearing)
        angles = scan.angle_min + scan.angle_increment * np.arange(W)
        wall = np.isfinite(ranges)
        self.assertGreater(wall.sum(), 40)
        np.testing.assert_allclose(ranges[wall], 2.0 / np.cos(angles[wall]), atol=0.02)
        self.assertAlmostEqual(ranges[W // 2], 2.0 / math.cos(angles[W // 2]), delta=2e-3)
        self.assertTrue(np.isnan(ranges[W - 6:]).all(), "invalid pixels must stay NaN")
        self.assertTrue(np.isposinf(ranges[:3]).all(), "beyond range_max must be +Inf")


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "depthimage_to_laserscan", DepthImageToLaserScanTest)
