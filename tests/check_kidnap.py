#!/usr/bin/python3
"""Kidnapping (issue 16): a robot tracking on its way to a goal is lifted 5+ m away.

navigation.launch in the lobby with the auto_localizer's lost check on: amcl starts at the true
pose; a goal is sent; once the robot is under way sim_world teleports it (``sim/teleport``: the
wheels and the odometry know nothing of it). amcl keeps a confident estimate at the old place; the
auto_localizer must notice that the scans no longer fit there, stop the robot (cancel the goal),
localise again by its global search and hand amcl the new place - within 60 s of simulated time
of the teleport - and the goal sent again must then be reached.
"""
import math
import time
import unittest

import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose2D

from diffbot_base.ros.tf import lookup_pose2d
from faults_nav import NavProbe

GOAL = (3.5, -1.0)               # south of the hall, between the bench and the pillars
TELEPORT = (6.5, 3.2, math.pi)   # the north-east corner, facing west: 6.7 m from the start


class Kidnap(unittest.TestCase):
    def test_kidnapped_robot_is_found_again_and_reaches_its_goal(self):
        c = NavProbe("kidnap_test", clock="sim")
        c.wait_ready(self)
        teleport = rospy.Publisher("sim/teleport", Pose2D, queue_size=1, latch=True)
        c.sim_sleep(3.0)
        c.send_goal(*GOAL)
        t_send = rospy.get_time()
        c.wait_for(lambda: c.travelled(t_send) > 0.5, 120.0, "the robot under way", self)
        x0, y0 = c.truth_now()[1:3]
        teleport.publish(Pose2D(*TELEPORT))
        c.wait_for(lambda: math.hypot(c.truth_now()[1] - TELEPORT[0], c.truth_now()[2] - TELEPORT[1]) < 0.3,
                   20.0, "the teleport", self)
        t_kidnap = rospy.get_time()
        c.say("teleported from (%.2f, %.2f) to (%.2f, %.2f): %.1f m", x0, y0, TELEPORT[0], TELEPORT[1],
              math.hypot(TELEPORT[0] - x0, TELEPORT[1] - y0))
        self.assertGreater(math.hypot(TELEPORT[0] - x0, TELEPORT[1] - y0), 5.0)

        def relocalised():
            return any(m.name.lstrip("/") == "auto_localizer" and "localised at" in m.msg
                       and m.header.stamp.to_sec() >= t_kidnap for m in c.logs)
        c.wait_for(relocalised, 400.0, "the auto_localizer to localise again", self)
        t_found = rospy.get_time()
        c.say("localised again %.1f s (simulated) after the teleport", t_found - t_kidnap)
        self.assertTrue(c.has_log("auto_localizer", "the robot is lost"), "lost without saying so")
        self.assertLessEqual(t_found - t_kidnap, 60.0, "re-localising took too long")
        c.sim_sleep(3.0)                                     # amcl takes the pose
        truth = c.truth_now()
        est = lookup_pose2d(c.tf_buffer, "map", "base_link")
        err = math.hypot(est[0] - truth[1], est[1] - truth[2])
        c.say("amcl after the re-localisation: %.2f m from the truth", err)
        self.assertLess(err, 0.4)
        # the goal was cancelled when the robot was stopped: send it again
        c.send_goal(*GOAL)
        state = c.wait_goal(400.0)
        self.assertEqual(state, GoalStatus.SUCCEEDED, "goal after the kidnap: state %d" % state)
        truth = c.truth_now()
        self.assertLess(math.hypot(truth[1] - GOAL[0], truth[2] - GOAL[1]), 0.6)


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "kidnap_test", Kidnap)
