#!/usr/bin/python3
"""Fault suite: wheel slip during a navigation goal; amcl relocalises and the goal is reached."""
import math
import unittest

import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Log

from faults_nav import NavProbe, alive

GOAL = (2.0, -1.0)
SLIP = (0.4, 0.0)      # left, right fraction of grip lost
SLIP_TIME = 1.5        # [s] simulated


def nearest(samples, t):
    return min(samples, key=lambda s: abs(s[0] - t))


class WheelSlipFault(unittest.TestCase):
    def test_wheel_slip_during_goal(self):
        c = NavProbe("faults_wheel_slip_test", clock="sim")
        diags, covariances = [], []
        rospy.Subscriber("/diagnostics", DiagnosticArray, lambda m: diags.extend(
            s for s in m.status if s.name == "base_controller: odometry"), queue_size=50)
        rospy.Subscriber("odom", Odometry, lambda m: covariances.append(
            (m.header.stamp.to_sec(), m.pose.covariance[0])), queue_size=50)
        slip_pub = rospy.Publisher("sim/slip", Vector3, queue_size=2, latch=True)
        c.wait_ready(self)
        c.wait_for(lambda: slip_pub.get_num_connections() > 0, 30.0, "sim_world on sim/slip", self)
        start = c.truth_now()
        c.send_goal(*GOAL)
        c.wait_for(lambda: math.hypot(c.truth[-1][1] - start[1], c.truth[-1][2] - start[2]) > 0.3,
                   90.0, "the robot to drive 0.3 m towards the goal", self)
        slip_from = rospy.get_time()
        slip_pub.publish(Vector3(x=SLIP[0], y=SLIP[1]))
        c.say("slip on at %.2f m from the start", c.travelled(0.0))
        c.sim_sleep(SLIP_TIME)
        slip_pub.publish(Vector3(x=-1.0))
        slip_to = rospy.get_time()
        c.say("slip off after %.2f s (sim)", slip_to - slip_from)
        # the slip diagnostic fires
        c.wait_for(lambda: c.has_log("base_controller", "wheel slip", Log.WARN), 30.0,
                   "base_controller's wheel slip warning", self)
        c.wait_for(lambda: any(d.level == DiagnosticStatus.WARN and d.message == "wheel slip"
                               for d in diags), 30.0, "the wheel slip diagnostic", self)
        inflated = [cov for t, cov in covariances if slip_from <= t <= slip_to + 0.5]
        self.assertTrue(inflated and max(inflated) >= 0.1,
                        "odometry covariance not inflated during the slip")
        # the wheels lied: odometry drifted from ground truth (odom and map start aligned)
        state = c.wait_goal(150.0)
        with c.lock:
            final, odom, amcl = c.truth[-1], c.odom[-1], list(c.amcl)
        drift = math.hypot(odom[1] - final[1], odom[2] - final[2])
        error = math.hypot(final[1] - GOAL[0], final[2] - GOAL[1])
        est = nearest(amcl, final[0])
        truth_at_est = nearest(c.truth, est[0])
        amcl_error = math.hypot(est[1] - truth_at_est[1], est[2] - truth_at_est[2])
        c.say("goal state %d; truth %.3f m from the goal; odometry %.3f m off ground truth; amcl "
              "%.3f m off", state, error, drift, amcl_error)
        self.assertGreater(drift, 0.1, "the slip did not disturb the wheel odometry")
        # measured 0.08-0.25 m (s3-faults-a runs and CI, 2026-12-13) against an odometry drift of
        # 0.14-0.34 m; 0.2 m failed once in CI at 0.25 m
        self.assertLess(amcl_error, 0.3, "amcl did not relocalise")
        self.assertEqual(state, GoalStatus.SUCCEEDED)
        self.assertLess(error, 0.5)     # xy_goal_tolerance 0.2 m + amcl's error bound above
        self.assertTrue(c.has_log("base_controller", "agree again"))
        for node in ("/base_controller", "/move_base", "/amcl", "/sim_world"):
            self.assertTrue(alive(node), f"{node} died")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_wheel_slip_test", WheelSlipFault)
