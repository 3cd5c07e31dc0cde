#!/usr/bin/python3
"""Fault suite: the firmware reboots (counters at zero, rosserial unconfigured) while driving."""
import math
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist, Vector3Stamped
from rosgraph_msgs.msg import Log
from std_srvs.srv import Empty

from faults_nav import NavProbe, alive, node_pid

WHEEL_CIRCUMFERENCE = math.pi * 0.1   # [m] config/base_controller.yaml wheel_diameter
V = 0.2                               # [m/s] commanded


class FirmwareResetFault(unittest.TestCase):
    def test_firmware_reset_while_driving(self):
        c = NavProbe("faults_firmware_reset_test", clock="sim")
        wheels = []      # (stamp, mean true wheel rpm) from firmware_sim's sim/wheel_rpm
        rpm_times = []   # arrival (wall) of the rpm messages over the link
        rospy.Subscriber("sim/wheel_rpm", Vector3Stamped, lambda m: wheels.append(
            (m.header.stamp.to_sec(), 0.5 * (m.vector.x + m.vector.y))), queue_size=100)
        rospy.Subscriber("rpm", Vector3Stamped, lambda m: rpm_times.append(time.monotonic()),
                         queue_size=100)
        cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=10)
        c.wait_for(lambda: c.odom and len(rpm_times) > 3 and cmd_pub.get_num_connections() > 0,
                   40.0, "odom, rpm and serial_node on cmd_vel", self)
        pid = node_pid("/serial_node")
        reset = rospy.ServiceProxy("firmware_sim/reset", Empty)
        reset.wait_for_service(20.0)
        stop = threading.Event()

        def drive():    # move_base's 10 Hz of cmd_vel, all along
            twist = Twist()
            twist.linear.x = V
            while not stop.is_set() and not rospy.is_shutdown():
                cmd_pub.publish(twist)
                time.sleep(0.1)

        driver = threading.Thread(target=drive, daemon=True)
        driver.start()
        try:
            c.wait_for(lambda: c.odom[-1][4] > 0.8 * V, 20.0, "the robot to reach speed", self)
            time.sleep(1.0)
            with c.lock:
                before = c.odom[-1]
            t0 = before[0]
            c.say("firmware reset at odom x = %.3f m", before[1])
            reset()
            reset_wall = time.monotonic()
            c.wait_for(lambda: c.has_log("serial_node", "no data from the device", Log.WARN), 20.0,
                       "serial_node's warning about the silent device", self)
            c.wait_for(lambda: c.has_log("serial_node", "re-synced", Log.WARN), 20.0,
                       "serial_node's log line about the re-sync", self)
            back = len(rpm_times)
            c.wait_for(lambda: len(rpm_times) > back + 10, 20.0, "rpm after the re-sync", self)
            c.wait_for(lambda: c.odom[-1][4] > 0.8 * V, 20.0, "the wheels to turn again", self)
            gap = min((t for t in rpm_times if t > reset_wall), default=math.inf) - reset_wall
            with c.lock:
                t1 = c.odom[-1][0]
            time.sleep(2.0)
        finally:
            stop.set()
            driver.join()
        with c.lock:
            odom = [o for o in c.odom if o[0] >= t0]
            wheels_copy = list(wheels)

        def true_travel(a, b):
            w = [x for x in wheels_copy if a <= x[0] <= b]
            return sum(0.5 * (p[1] + q[1]) / 60.0 * WHEEL_CIRCUMFERENCE * (q[0] - p[0])
                       for p, q in zip(w, w[1:]))

        def odom_travel(a, b):
            o = [x for x in odom if a <= x[0] <= b]
            return math.hypot(o[-1][1] - o[0][1], o[-1][2] - o[0][2])

        # continuous pose: no step larger than the fastest motion allows
        steps = [(math.hypot(b[1] - a[1], b[2] - a[2]), b[0] - a[0]) for a, b in zip(odom, odom[1:])]
        worst = max(d - 0.6 * dt for d, dt in steps)
        self.assertLess(worst, 0.02, "odometry jumped at the firmware reset")
        for o in odom:
            self.assertLess(abs(o[2]), 0.05)   # straight on: no heading or lateral jump
            self.assertLess(abs(o[3]), 0.05)
        t2 = odom[-1][0]
        whole, whole_true = odom_travel(t0, t2), true_travel(t0, t2)
        after, after_true = odom_travel(t1, t2), true_travel(t1, t2)
        c.say("rpm back %.1f s after the reset; odom travel %.3f m for %.3f m of true wheel travel "
              "(the device drives on cmd_vel while unconfigured, unheard); after the re-sync "
              "%.3f m for %.3f m; worst step excess %.4f m", gap, whole, whole_true, after,
              after_true, worst)
        # after the re-sync odometry follows the wheels again
        self.assertAlmostEqual(after, after_true, delta=0.02 + 0.05 * after_true)
        # what is lost is at most the travel during the silence (no jump forward, no reset to 0)
        self.assertLessEqual(whole, whole_true + 0.02)
        self.assertGreater(whole, whole_true - 0.3 * (gap + 0.5))
        self.assertTrue(c.has_log("firmware_sim", "firmware reset", Log.WARN))
        for node in ("/serial_node", "/base_controller", "/firmware_sim"):
            self.assertTrue(alive(node), f"{node} died")
        self.assertEqual(node_pid("/serial_node"), pid, "serial_node exited and was respawned")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_firmware_reset_test", FirmwareResetFault)
