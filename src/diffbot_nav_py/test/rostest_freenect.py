#!/usr/bin/python3
"""rostest client: writes a fakenect recording of a flat wall, checks kinect_freenect's images and
the scan made from them."""
import math
import shutil
import threading
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image, LaserScan

from diffbot_nav_py.freenect import HEIGHT, WIDTH, write_fakenect_recording
from diffbot_nav_py.ros.depth_image import image_to_array

WALL_MM = 2000


class FreenectTest(unittest.TestCase):
    def test_replay(self):
        rospy.init_node("freenect_test")
        lock = threading.Lock()
        got = {"image": [], "info": [], "scan": []}

        def store(key):
            def cb(msg):
                with lock:
                    got[key].append(msg)
            return cb
        rospy.Subscriber("camera/depth/image_raw", Image, store("image"), queue_size=5)
        rospy.Subscriber("camera/depth/camera_info", CameraInfo, store("info"), queue_size=5)
        rospy.Subscriber("scan", LaserScan, store("scan"), queue_size=5)
        rospy.sleep(1.0)
        with lock:
            self.assertFalse(got["image"], "images before the recording existed")
        path = rospy.get_param("~recording")
        frame = np.full((HEIGHT, WIDTH), WALL_MM, np.uint16)
        frame[:, -40:] = 0                        # invalid band on the right edge
        try:
            write_fakenect_recording(path, [frame] * 20)
            deadline = rospy.Time.now() + rospy.Duration(20.0)
            while rospy.Time.now() < deadline:
                with lock:
                    if len(got["scan"]) >= 3:
                        break
                rospy.sleep(0.05)
        finally:
            shutil.rmtree(path, ignore_errors=True)
        with lock:
            self.assertGreaterEqual(len(got["scan"]), 3, "no scans from the fakenect replay")
            image, info, scan = got["image"][-1], got["info"][-1], got["scan"][-1]
        self.assertEqual((image.encoding, image.width, image.height), ("16UC1", WIDTH, HEIGHT))
        self.assertEqual(image.header.frame_id, "camera_depth_optical_frame")
        depth = image_to_array(image)
        self.assertLessEqual(abs(int(depth[240, 320]) - WALL_MM), 7)
        self.assertTrue((depth[:, -40:] == 0).all())
        self.assertAlmostEqual(info.K[0], 575.8157, places=3)
        # the scan: a flat wall 2 m ahead seen at 2/cos(bearing); right edge NaN
        r = np.array(scan.ranges)
        a = scan.angle_min + scan.angle_increment * np.arange(r.size)
        wall = np.isfinite(r)
        self.assertGreater(wall.sum(), 500)
        np.testing.assert_allclose(r[wall], (WALL_MM / 1000.0) / np.cos(a[wall]), atol=0.03)
        self.assertTrue(np.isnan(r[:30]).all())


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "freenect_test", FreenectTest)
