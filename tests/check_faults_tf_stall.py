#!/usr/bin/python3
"""Fault suite: tf odom -> base_link stalls mid-goal (base_controller frozen), then resumes."""
import math
import unittest

import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from rosgraph_msgs.msg import Log

from faults_nav import NavProbe, alive, node_pid

GOAL = (1.5, 0.0)
STALL = 6.0   # [s] of simulated time with odom -> base_link frozen


class TfStallFault(unittest.TestCase):
    def test_tf_stalls_mid_goal(self):
        c = NavProbe("faults_tf_stall_test", clock="sim")
        c.wait_ready(self)
        pid = node_pid("/base_controller")
        self.assertIsNotNone(pid)
        start = c.truth_now()
        c.send_goal(*GOAL)
        c.wait_for(lambda: math.hypot(c.truth[-1][1] - start[1], c.truth[-1][2] - start[2]) > 0.3,
                   90.0, "the robot to drive 0.3 m towards the goal", self)
        c.say("freezing base_controller (pid %d) at %.2f m from the start", pid, c.travelled(0.0))
        frozen_at = rospy.get_time()
        c.freeze("/base_controller")
        try:
            # the robot stops: zero cmd_vel within 2.5 s (sim), then no motion and no command
            c.sim_sleep(max(0.0, frozen_at + 2.5 - rospy.get_time()))
            with c.lock:
                last_cmd = c.cmds[-1]
            self.assertEqual(last_cmd[1:], (0.0, 0.0), "cmd_vel not zero with tf stale")
            still_from = rospy.get_time()
            c.sim_sleep(max(1.5, frozen_at + STALL - rospy.get_time()))
            moved = c.travelled(still_from)
            with c.lock:
                moving_cmds = [m for m in c.cmds if m[0] > still_from and (m[1] or m[2])]
            c.say("%.3f m travelled, %d non-zero commands while tf was stale", moved,
                  len(moving_cmds))
            self.assertLess(moved, 0.02, "the robot kept moving on a stale tf")
            self.assertEqual(moving_cmds, [])
            # move_base said why; amcl noticed the missing odom -> base_link
            c.wait_for(lambda: c.has_log("move_base", "transform_tolerance", Log.WARN), 20.0,
                       "move_base's warning about the stale robot pose", self)
            c.wait_for(lambda: c.has_log("move_base", "no robot pose", Log.WARN), 20.0,
                       "move_base stopping for want of a robot pose", self)
            c.wait_for(lambda: c.has_log("amcl", "odom -> base_link", Log.WARN), 20.0,
                       "amcl's warning about the missing odom -> base_link", self)
            for node in ("/move_base", "/amcl"):
                self.assertTrue(alive(node), f"{node} died")
        finally:
            c.thaw_all()
        c.say("base_controller resumed after %.1f s (sim)", rospy.get_time() - frozen_at)
        state = c.wait_goal(120.0)
        final = c.truth_now()
        error = math.hypot(final[1] - GOAL[0], final[2] - GOAL[1])
        c.say("goal state %d, %.3f m from the goal", state, error)
        self.assertIn(state, (GoalStatus.SUCCEEDED, GoalStatus.ABORTED))
        if state == GoalStatus.SUCCEEDED:
            self.assertLess(error, 0.35)
        c.sim_sleep(1.0)              # the braking of the last command (smoother, firmware loop)
        rest_from = rospy.get_time()
        c.sim_sleep(1.5)
        self.assertLess(c.travelled(rest_from), 0.02, "the robot moves after the goal ended")
        for node in ("/move_base", "/amcl", "/base_controller"):
            self.assertTrue(alive(node), f"{node} died")
        self.assertEqual(node_pid("/base_controller"), pid)


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_tf_stall_test", TfStallFault)
