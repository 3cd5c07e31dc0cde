#!/usr/bin/python3
"""Fault suite: the serial cable is pulled mid-goal, then plugged back."""
import math
import time
import unittest

import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from rosgraph_msgs.msg import Log
from std_srvs.srv import SetBool

from faults_nav import NavProbe, alive, node_pid

GOAL = (1.5, 0.0)


class SerialPullFault(unittest.TestCase):
    def test_cable_pulled_mid_goal(self):
        c = NavProbe("faults_serial_pull_test", clock="sim")
        c.wait_ready(self)
        pid = node_pid("/serial_node")
        self.assertIsNotNone(pid)
        unplug = rospy.ServiceProxy("firmware_sim/unplug", SetBool)
        unplug.wait_for_service(30.0)
        start = c.truth_now()
        c.send_goal(*GOAL)
        # the robot is on its way
        c.wait_for(lambda: math.hypot(c.truth[-1][1] - start[1], c.truth[-1][2] - start[2]) > 0.3,
                   90.0, "the robot to drive 0.3 m towards the goal", self)
        c.say("cable pulled at %.2f m from the start", c.travelled(0.0))
        self.assertTrue(unplug(True).success)
        pulled = rospy.get_time()
        # serial_node says so, clearly, and goes on trying to open the port
        c.wait_for(lambda: c.has_log("serial_node", "lost serial port", Log.WARN), 30.0,
                   "serial_node's log line about the lost port", self)
        c.wait_for(lambda: c.has_log("serial_node", "error opening serial", Log.ERROR), 30.0,
                   "serial_node's log line about reopening the port", self)
        # the robot stops: base_controller has no rpm (zero twist, a warning) and the wheels stop
        c.wait_for(lambda: c.has_log("base_controller", "no valid rpm", Log.WARN), 30.0,
                   "base_controller's warning about missing rpm", self)
        c.say("serial_node and base_controller logged the loss")
        c.sim_sleep(2.0)
        with c.lock:
            odom_twist = c.odom[-1][4:]
        self.assertEqual(odom_twist, (0.0, 0.0), "odom twist not zero with the link down")
        t_still = rospy.get_time()
        c.sim_sleep(2.0)
        moved = c.travelled(t_still)
        c.say("faults_serial_pull: %.3f m travelled in 2 s with the cable pulled", moved)
        self.assertLess(moved, 0.01, "the robot kept moving with the cable pulled")
        # nothing died; serial_node was not respawned
        for node in ("/serial_node", "/base_controller", "/move_base", "/amcl", "/firmware_sim"):
            self.assertTrue(alive(node), f"{node} died")
        self.assertEqual(node_pid("/serial_node"), pid, "serial_node exited and was respawned")
        self.assertIn(c.client.get_state(), (GoalStatus.ACTIVE, GoalStatus.PENDING))
        # plug back: serial_node reconnects by itself and the goal is reached
        n_connected = len(c.log_lines("serial_node", "connected to"))
        c.say("robot stopped, nodes alive; plugging back")
        self.assertTrue(unplug(False).success)
        c.wait_for(lambda: len(c.log_lines("serial_node", "connected to")) > n_connected, 30.0,
                   "serial_node to reconnect", self)
        c.say("serial_node reconnected")
        state = c.wait_goal(120.0)
        final = c.truth_now()
        error = math.hypot(final[1] - GOAL[0], final[2] - GOAL[1])
        c.say("faults_serial_pull: outage %.1f s (sim), goal state %d, %.3f m from the goal",
                      rospy.get_time() - pulled, state, error)
        self.assertEqual(state, GoalStatus.SUCCEEDED)
        self.assertLess(error, 0.35)
        self.assertEqual(node_pid("/serial_node"), pid)


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_serial_pull_test", SerialPullFault)
