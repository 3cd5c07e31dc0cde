#!/usr/bin/python3
"""rostest client: base_controller fed with the firmware-level topics of a simulator bag.

The .test runs base_controller (base.launch hardware_link:=false) and plays only /rpm, /gyro and
/base_pose_ground_truth of a bag from tests/record_bags.py (`rosbag play --clock --topics`), so
the odometry under test is the node's own. Checks, each optional (private params):

- ~same_as_recorded (bool): every published odom equals the bag's recorded /odom at that stamp
  within 1e-6 m / rad (the recorder runs base_controller's odometry library on the same rpm: the
  node integrates each rpm message exactly once, over its own dt);
- ~max_final_error [m] and ~max_drift [fraction of the path length]: the last odom against the
  ground truth at its stamp (the robot starts at the world origin, so odom = world frame);
- ~better_than_recorded (bool): the final error is below the recorded (wheels-only) odometry's;
- ~expect_slip (bool): /diagnostics reports "wheel slip" (WARN) at least once, or never (false).
"""
import math
import threading
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry

from diffbot_base.conversions import quaternion_to_yaw
from diffbot_base.geometry import wrap_angle


def pose_of(msg):
    p = msg.pose.pose
    return p.position.x, p.position.y, quaternion_to_yaw(p.orientation)


class OdomBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_odom_bag")
        cls.lock = threading.Lock()
        cls.odom, cls.truth, cls.slip = {}, {}, []
        cls.last_wall = None
        rospy.Subscriber("odom", Odometry, cls.on_odom, queue_size=200)
        rospy.Subscriber("base_pose_ground_truth", Odometry, cls.on_truth, queue_size=200)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics, queue_size=50)
        cls.recorded = {}
        with rosbag.Bag(rospy.get_param("~bag")) as bag:
            for _topic, msg, _t in bag.read_messages(["/odom"]):
                cls.recorded[round(msg.header.stamp.to_sec(), 6)] = pose_of(msg)
        deadline = time.time() + rospy.get_param("~timeout", 60.0)
        idle = rospy.get_param("~idle", 3.0)
        while time.time() < deadline and not rospy.is_shutdown():
            if cls.last_wall is not None and time.time() - cls.last_wall > idle:
                break
            time.sleep(0.1)

    @classmethod
    def on_odom(cls, msg):
        with cls.lock:
            cls.odom[round(msg.header.stamp.to_sec(), 6)] = pose_of(msg)

    @classmethod
    def on_truth(cls, msg):
        with cls.lock:
            cls.truth[round(msg.header.stamp.to_sec(), 6)] = pose_of(msg)
            cls.last_wall = time.time()

    @classmethod
    def on_diagnostics(cls, msg):
        for status in msg.status:
            if status.name.startswith("base_controller") and status.level == DiagnosticStatus.WARN \
                    and status.message == "wheel slip":
                with cls.lock:
                    cls.slip.append(msg.header.stamp.to_sec())

    def common(self):
        with self.lock:
            stamps = sorted(set(self.odom) & set(self.truth))
        self.assertGreater(len(stamps), 100, "too few odom messages at ground-truth stamps")
        return stamps

    def final_error(self, poses, stamps):
        last = stamps[-1]
        return math.hypot(poses[last][0] - self.truth[last][0], poses[last][1] - self.truth[last][1])

    def path_length(self, stamps):
        xy = np.array([self.truth[s][:2] for s in stamps])
        return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))

    def test_odometry_against_ground_truth(self):
        stamps = self.common()
        error = self.final_error(self.odom, stamps)
        length = self.path_length(stamps)
        recorded = self.final_error(self.recorded, [s for s in stamps if s in self.recorded])
        print(f"[check_odom_bag] {len(stamps)} odom messages, path {length:.2f} m: final error "
              f"{error:.3f} m ({100 * error / length:.1f} %), recorded wheel odometry {recorded:.3f} m; "
              f"slip warnings {len(self.slip)}")
        rospy.loginfo("check_odom_bag: final error %.3f m over %.2f m (recorded odometry %.3f m), "
                      "%d slip warnings", error, length, recorded, len(self.slip))
        if rospy.has_param("~max_final_error"):
            self.assertLessEqual(error, rospy.get_param("~max_final_error"))
        if rospy.has_param("~max_drift"):
            self.assertLessEqual(error / length, rospy.get_param("~max_drift"))
        if rospy.get_param("~better_than_recorded", False):
            self.assertLess(error, recorded, "the gyro did not improve on the wheel odometry")

    def test_same_as_recorded(self):
        if not rospy.get_param("~same_as_recorded", False):
            return
        with self.lock:
            stamps = [s for s in self.odom if s in self.recorded]
            worst = max(max(abs(self.odom[s][0] - self.recorded[s][0]), abs(self.odom[s][1] - self.recorded[s][1]),
                            abs(wrap_angle(self.odom[s][2] - self.recorded[s][2])))
                        for s in stamps)
        self.assertGreater(len(stamps), 100)
        self.assertLess(worst, 1e-6, f"base_controller's odom differs from the recorded by {worst:.2e}")

    def test_slip_diagnostic(self):
        if not rospy.has_param("~expect_slip"):
            return
        with self.lock:
            slip = list(self.slip)
        if rospy.get_param("~expect_slip"):
            self.assertTrue(slip, "base_controller never reported wheel slip on a slipping drive")
        else:
            self.assertEqual(slip, [], "base_controller reported wheel slip on a drive without slip")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "check_odom_bag", OdomBagTest)
