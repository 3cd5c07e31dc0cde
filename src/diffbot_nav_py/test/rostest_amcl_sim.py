#!/usr/bin/python3
"""rostest client: amcl on the simulated robot (sim.launch: firmware_sim, base_controller,
sim_world, simulated Kinect -> depthimage_to_laserscan). Drives a scripted cmd_vel (a turn on
the spot, then forward) and compares tf map -> base_link with base_pose_ground_truth.

Private params: ~tol_d [m], ~tol_a [rad], ~check_after [s of drive time].
"""
import math
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry

PKG = "diffbot_nav_py"
# (seconds, v [m/s], omega [rad/s])
SCRIPT = [(12.0, 0.0, 0.5), (8.0, 0.15, 0.0), (6.0, 0.0, -0.5), (6.0, 0.15, 0.1)]


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class AmclSimTest(unittest.TestCase):
    def test_tracking_on_the_simulated_robot(self):
        rospy.init_node("amcl_sim_test")
        tol_d = float(rospy.get_param("~tol_d", 0.2))
        tol_a = float(rospy.get_param("~tol_a", 0.1))
        check_after = float(rospy.get_param("~check_after", 6.0))
        lock = threading.Lock()
        truth, clouds = [], []
        rospy.Subscriber("base_pose_ground_truth", Odometry,
                         lambda m: truth.append((m.header.stamp, m.pose.pose)), queue_size=50)
        rospy.Subscriber("particlecloud", PoseArray, lambda m: clouds.append(len(m.poses)), queue_size=5)
        buf = tf2_ros.Buffer(rospy.Duration(120.0))
        tf2_ros.TransformListener(buf)
        cmd = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        deadline = time.time() + 60.0
        while time.time() < deadline and not (clouds and truth):
            time.sleep(0.1)
        self.assertTrue(clouds and truth, "no particlecloud or ground truth (sim or amcl not up)")
        # wait for the first map -> odom (amcl got scans and tf)
        while time.time() < deadline:
            if buf.can_transform("map", "base_link", rospy.Time(0)):
                break
            time.sleep(0.1)
        start = rospy.Time.now()
        for duration, v, w in SCRIPT:
            end = rospy.Time.now() + rospy.Duration(duration)
            while rospy.Time.now() < end and not rospy.is_shutdown():
                cmd.publish(Twist(linear=Twist().linear.__class__(v, 0, 0),
                                  angular=Twist().angular.__class__(0, 0, w)))
                rospy.sleep(0.1)
        cmd.publish(Twist())
        rospy.sleep(1.0)
        with lock:
            samples = [(s, p) for s, p in truth if (s - start).to_sec() > check_after]
        errors = []
        for stamp, pose in samples[::5]:
            try:
                t = buf.lookup_transform("map", "base_link", stamp).transform
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
                continue
            errors.append(((stamp - start).to_sec(), math.hypot(t.translation.x - pose.position.x, t.translation.y - pose.position.y),
                           abs(math.remainder(yaw_of(t.rotation) - yaw_of(pose.orientation), 2 * math.pi))))
        self.assertGreater(len(errors), 0.8 * len(samples[::5]), "map -> base_link missing")
        worst_d = max(e[1] for e in errors)
        worst_a = max(e[2] for e in errors)
        rospy.loginfo("amcl_sim_test: %d checks; position error max %.3f m, mean %.3f m; yaw max %.3f rad",
                      len(errors), worst_d, sum(e[1] for e in errors) / len(errors), worst_a)
        rospy.loginfo("amcl_sim_test: errors (t, d, a): %s",
                      " ".join(f"({t:.1f},{d:.2f},{a:.2f})" for t, d, a in errors[::4]))
        self.assertLessEqual(worst_d, tol_d)
        self.assertLessEqual(worst_a, tol_a)


if __name__ == "__main__":
    rostest.rosrun(PKG, "amcl_sim_test", AmclSimTest)
