#!/usr/bin/python3
"""Checks the scripted square of odometry_demo.test: corners at 0.2 m, back at the origin."""
import math
import threading
import unittest

import rospy
import rostest
from nav_msgs.msg import Odometry

from diffbot_base.conversions import quaternion_to_yaw


class OdometryDemoTest(unittest.TestCase):
    def test_square_closes(self):
        rospy.init_node("check_odometry_demo")
        poses = []
        lock = threading.Lock()

        def on_odom(msg):
            p = msg.pose.pose
            with lock:
                poses.append((p.position.x, p.position.y, quaternion_to_yaw(p.orientation)))

        rospy.Subscriber("odom", Odometry, on_odom)
        # 4 x (1 s + pi s) of driving after a 0.5 s delay; wait until the last quarter turn ends
        deadline = rospy.Time.now() + rospy.Duration(60.0)
        while rospy.Time.now() < deadline:
            rospy.sleep(0.5)
            with lock:
                far_corner = any(p[1] > 0.19 for p in poses)
                home = bool(poses) and abs(poses[-1][0]) < 1e-6 and abs(poses[-1][1]) < 1e-6 \
                    and math.cos(poses[-1][2]) > 1 - 1e-9
            if far_corner and home:
                break
        with lock:
            xs = [p[0] for p in poses]
            ys = [p[1] for p in poses]
            final = poses[-1]
        self.assertAlmostEqual(max(xs), 0.2, delta=1e-6)
        self.assertAlmostEqual(max(ys), 0.2, delta=1e-6)
        self.assertAlmostEqual(final[0], 0.0, delta=1e-6)
        self.assertAlmostEqual(final[1], 0.0, delta=1e-6)
        self.assertAlmostEqual(math.cos(final[2]), 1.0, delta=1e-9)


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "odometry_demo", OdometryDemoTest)
