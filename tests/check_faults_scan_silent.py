#!/usr/bin/python3
"""Fault suite: the scan stops mid-goal and comes back (maps/test_room)."""
import math
import time
import unittest

import rostest
from rosgraph_msgs.msg import Log

from faults_nav import NavProbe, alive

GOAL = (1.5, 0.0)


class ScanSilentFault(unittest.TestCase):
    def setUp(self):
        self.probe = NavProbe("faults_scan_silent_test", clock="wall")

    def tearDown(self):
        self.probe.thaw_all()

    def test_scan_silent_then_back(self):
        probe = self.probe
        t_fault = probe.freeze_mid_goal(self, GOAL, "/depthimage_to_laserscan")
        scans = probe.scans
        self.assertTrue(probe.wait_for(lambda: probe.monitor_state() == "no_data", 30.0),
                        f"collision monitor state {probe.monitor_state()}")
        t_stop = probe.assert_stops(self)
        coast = probe.moved_since(t_fault)
        time.sleep(4.0)
        self.assertLessEqual(probe.scans - scans, 2, "the scan was not silent")
        self.assertLess(probe.moved_since(t_stop), 0.02)
        moving = [c for c in probe.cmds_since(t_stop) if c[1] != 0.0 or c[2] != 0.0]
        self.assertEqual(moving, [], "non-zero cmd_vel while the scan is silent")
        self.assertEqual(probe.client.get_state(), 1, "the goal should wait (ACTIVE), not end")
        self.assertTrue(probe.log_lines("/collision_monitor", "NO_DATA (no recent valid scan)", (Log.WARN,)))
        stale = [m.msg for m in probe.log_lines("/move_base", levels=(Log.WARN,)) if m.header.stamp.to_sec() > 0
                 and ("Sensor data is out of date" in m.msg or "robot pose" in m.msg)]
        self.assertTrue(stale, "move_base said nothing about the stale scan / pose")
        for node in ("/amcl", "/move_base", "/collision_monitor"):
            self.assertTrue(alive(node), node)
        stopped_for = time.time() - t_fault
        # the sensor comes back: the goal is reached
        probe.thaw_all()
        state, text = probe.wait_result(150.0)
        self.assertEqual(state, "SUCCEEDED", text)
        x, y = probe.pose()[:2]
        self.assertLess(math.hypot(x - GOAL[0], y - GOAL[1]), 0.5)   # amcl's error at a goal reaches 0.36-0.52 m (docs/faults-sensing.md)
        self.assertFalse(probe.collided())
        print(f"scan silent for {stopped_for:.1f} s wall, stopped {coast:.3f} m after the fault; first move_base line: {stale[0]!r}")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_scan_silent_test", ScanSilentFault)
