#!/usr/bin/python3
"""Fault suite: a goal in a wall and a goal off the map, then a valid goal (maps/test_room)."""
import math
import time
import unittest

import rostest
from rosgraph_msgs.msg import Log

from faults_nav import NavProbe, alive


class WallGoalFault(unittest.TestCase):
    def test_wall_goal_then_valid_goal(self):
        probe = NavProbe("faults_wall_goal_test", clock="wall")
        probe.wait_ready()
        x0, y0 = probe.pose()[:2]
        t0 = time.time()
        # the pillar of test_room (a 0.5 m box centred on (2.5, 1.0))
        probe.send_goal(2.5, 1.0)
        state, text = probe.wait_result(30.0)
        self.assertEqual(state, "ABORTED", text)
        self.assertIn("lies in an obstacle", text)
        # the outer wall band and far off the map
        probe.send_goal(10.0, 10.0)
        state, text = probe.wait_result(30.0)
        self.assertEqual(state, "ABORTED", text)
        self.assertIn("off the global costmap", text)
        time.sleep(1.0)
        moving = [c for c in probe.cmds_since(t0) if c[1] != 0.0 or c[2] != 0.0]
        self.assertEqual(moving, [], "the base was commanded to move for a rejected goal")
        self.assertLess(probe.moved_since(t0), 0.02)
        errors = [m.msg for m in probe.log_lines("/move_base", levels=(Log.ERROR,))]
        self.assertTrue(any("lies in an obstacle" in m for m in errors), errors)
        self.assertTrue(any("off the global costmap" in m for m in errors), errors)
        self.assertTrue(alive("/move_base"))
        # the next valid goal, 1 m ahead, is reached
        probe.send_goal(x0 + 1.0, y0)
        state, text = probe.wait_result(150.0)
        self.assertEqual(state, "SUCCEEDED", text)
        x, y = probe.pose()[:2]
        self.assertLess(math.hypot(x - (x0 + 1.0), y - y0), 0.5)   # amcl's error at a goal
        self.assertFalse(probe.collided())


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_wall_goal_test", WallGoalFault)
