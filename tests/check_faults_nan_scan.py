#!/usr/bin/python3
"""Fault suite: mostly-NaN scans arrive mid-goal, then real ones again (maps/test_room)."""
import copy
import math
import threading
import time
import unittest

import rospy
import rostest
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan

from faults_nav import NavProbe, alive

GOAL = (1.5, 0.0)


class NanScanFault(unittest.TestCase):
    def setUp(self):
        self.probe = NavProbe("faults_nan_scan_test", clock="wall")
        self.stop = threading.Event()

    def tearDown(self):
        self.stop.set()
        self.probe.thaw_all()

    def publish_nan_scans(self, template):
        pub = rospy.Publisher("scan", LaserScan, queue_size=2)
        mostly = [r if i % 20 == 0 else float("nan") for i, r in enumerate(template.ranges)]
        every = [float("nan")] * len(template.ranges)
        k = 0
        while not self.stop.is_set() and not rospy.is_shutdown():
            msg = copy.deepcopy(template)
            msg.header.stamp = rospy.Time.now()
            # alternately all NaN, and 95 % NaN (every 20th beam keeps the last real reading)
            msg.ranges = every if k % 2 else mostly
            pub.publish(msg)
            k += 1
            time.sleep(0.1)

    def test_nan_scans_stop_the_robot(self):
        probe = self.probe
        t_fault = probe.freeze_mid_goal(self, GOAL, "/depthimage_to_laserscan")
        template = copy.deepcopy(probe.last_scan)
        threading.Thread(target=self.publish_nan_scans, args=(template,), daemon=True).start()
        self.assertTrue(probe.wait_for(lambda: probe.monitor_state() == "no_data", 30.0),
                        f"collision monitor state {probe.monitor_state()}: it trusts the NaN scans")
        t_stop = probe.assert_stops(self, " on NaN scans")
        coast = probe.moved_since(t_fault)
        time.sleep(4.0)
        self.assertLess(probe.moved_since(t_stop), 0.02)
        # no drive while blind; a turn on the spot may pass (the collision monitor lets it through
        # while blind scans keep coming, so a robot nose to nose with an obstacle can turn away:
        # docs/safety.md) — seen once on a loaded machine, 0.02 rad/s after the stop
        moving = [c for c in probe.cmds_since(t_stop) if c[1] != 0.0]
        self.assertEqual(moving, [], "a forward or backward cmd_vel on NaN scans")
        # each node says what is wrong, throttled, and lives on
        self.assertTrue(probe.log_lines("/collision_monitor", "blind scan", (Log.WARN,)))
        self.assertTrue(probe.log_lines("/amcl", "no finite range", (Log.WARN,)))
        costmap = probe.log_lines("/move_base", "beams are NaN", (Log.WARN,))
        self.assertTrue(costmap, "the costmaps said nothing about the NaN scans")
        blind = probe.log_lines("/collision_monitor", "blind scan")
        self.assertLess(len(blind), 10, "the blind-scan warning is not throttled")
        for node in ("/amcl", "/move_base", "/collision_monitor"):
            self.assertTrue(alive(node), node)
        # real scans again: the goal is reached
        self.stop.set()
        probe.thaw_all()
        state, text = probe.wait_result(150.0)
        self.assertEqual(state, "SUCCEEDED", text)
        x, y = probe.pose()[:2]
        # amcl localised on the few stale beams and then on the thawed driver's stale scans (it
        # restarts on their stamps going back): its estimate may be off by more than usual
        self.assertLess(math.hypot(x - GOAL[0], y - GOAL[1]), 0.5)
        self.assertFalse(probe.collided())
        print(f"NaN scans: stopped {coast:.3f} m after the fault; {len(blind)} blind-scan warnings, "
              f"{len(costmap)} costmap warnings")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_nan_scan_test", NanScanFault)
