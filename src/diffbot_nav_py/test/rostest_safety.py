#!/usr/bin/python3
"""rostest client: velocity_smoother -> collision_monitor chain with scans from an upside-down laser."""
import math
import threading
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String


class SafetyTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("safety_test")
        cls.lock = threading.Lock()
        cls.out = []          # (receipt time, v, omega)
        cls.states = []
        cls.wall = None       # distance of a wall ahead of base_link, or None
        cls.scanning = True
        cls.cmd_pub = rospy.Publisher("cmd_vel_nav", Twist, queue_size=1)
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=1)
        rospy.Subscriber("cmd_vel", Twist, cls.on_out)
        rospy.Subscriber("collision_monitor/state", String, lambda m: cls.states.append(m.data))
        threading.Thread(target=cls.scan_loop, daemon=True).start()

    @classmethod
    def on_out(cls, msg):
        with cls.lock:
            cls.out.append((rospy.get_time(), msg.linear.x, msg.angular.z))

    @classmethod
    def scan_loop(cls):
        """10 Hz scans from the laser at x=0.1 m, rolled by pi: its +y points to the robot's -y."""
        rate = rospy.Rate(10)
        while not rospy.is_shutdown():
            if cls.scanning:
                scan = LaserScan()
                scan.header.stamp = rospy.Time.now()
                scan.header.frame_id = "/laser"            # leading slash, as old drivers send
                scan.angle_min, scan.angle_max = -0.5, 0.5
                scan.angle_increment = 1.0 / 59
                scan.range_min, scan.range_max = 0.05, 5.0
                ranges = []
                for i in range(60):
                    a = scan.angle_min + i * scan.angle_increment
                    # upside down (roll pi): laser angle a looks along robot angle -a; the wall is x = const
                    ranges.append((cls.wall - 0.1) / math.cos(a) if cls.wall is not None else float("inf"))
                ranges[7] = float("nan")
                scan.ranges = ranges
                cls.scan_pub.publish(scan)
            rate.sleep()

    def drive(self, v, omega, seconds):
        with self.lock:
            self.out.clear()
        end = rospy.get_time() + seconds
        while rospy.get_time() < end:
            msg = Twist()
            msg.linear.x, msg.angular.z = v, omega
            self.cmd_pub.publish(msg)
            rospy.sleep(0.05)
        with self.lock:
            return list(self.out)

    def wait_state(self, state, timeout=10.0):
        end = rospy.get_time() + timeout
        while rospy.get_time() < end and (not self.states or self.states[-1] != state):
            rospy.sleep(0.05)
        self.assertEqual(self.states[-1] if self.states else None, state)

    def test_chain(self):
        end = rospy.get_time() + 20
        while self.cmd_pub.get_num_connections() == 0 and rospy.get_time() < end:
            rospy.sleep(0.1)
        # the monitor has a scan (under load the first one comes late; until then it says no_data
        # and would hide the smoother's ramp): zero commands until it says free
        end = rospy.get_time() + 30
        while (not self.states or self.states[-1] != "free") and rospy.get_time() < end:
            self.cmd_pub.publish(Twist())
            rospy.sleep(0.05)
        # free space: the smoother ramps up, no faster than 1 m/s², to 0.5 m/s
        out = self.drive(0.5, 0.0, 2.0)
        self.assertTrue(out, "no cmd_vel came out of the chain")
        self.assertAlmostEqual(out[-1][1], 0.5, places=6)
        # a ramp, not a step: several increasing outputs below 0.5 before it (receipt times are not
        # asserted on: under load messages arrive in bursts)
        speeds = [v for _, v, _ in out]
        ramp = speeds[:next(i for i, v in enumerate(speeds) if v >= 0.5 - 1e-9)]
        rising = [v for v in ramp if v > 0.0]
        self.assertGreaterEqual(len(rising), 3, "the smoother jumped to 0.5 m/s: %s" % speeds[:12])
        self.assertTrue(all(b >= a - 1e-12 for a, b in zip(ramp, ramp[1:])))
        self.wait_state("free")
        # a wall 0.18 m ahead (3 cm beyond the front edge, inside the stop zone): stop at once
        SafetyTest.wall = 0.18
        out = self.drive(0.5, 0.0, 1.0)
        self.assertEqual(out[-1][1], 0.0)
        self.assertIn("stop", self.states)
        # backing away is allowed (slowed: the wall is in the slowdown zone)
        out = self.drive(-0.2, 0.0, 1.5)
        self.assertLess(out[-1][1], 0.0)
        self.assertGreater(out[-1][1], -0.2)
        # wall further away (0.45 m gap, about 1.1 s at 0.4 m/s): slowed by time to collision, not stopped
        SafetyTest.wall = 0.6
        out = self.drive(0.4, 0.0, 1.5)
        self.assertGreater(out[-1][1], 0.0)
        self.assertLess(out[-1][1], 0.4)
        # the scan goes silent: no data, the robot stops
        SafetyTest.scanning = False
        out = self.drive(0.4, 0.0, 1.5)
        self.assertEqual(out[-1][1], 0.0)
        self.wait_state("no_data")


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "safety_test", SafetyTest)
