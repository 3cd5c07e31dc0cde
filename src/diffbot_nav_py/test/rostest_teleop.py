#!/usr/bin/python3
"""rostest client for teleop: ~scenario joystick (fake device FIFO ~dev) or operator (tour in
the simulated room, this test turning cmd_vel into sim/wheel_rpm as firmware_sim would)."""
import math
import os
import struct
import threading
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool

D, L = 0.1, 0.23
AXIS, BUTTON, INIT = 0x02, 0x01, 0x80


def event(value, kind, number):
    return struct.pack("<IhBB", 0, value, kind, number)


class TeleopTest(unittest.TestCase):
    def setUp(self):
        rospy.init_node("teleop_test", anonymous=True)
        self.lock = threading.Lock()
        self.cmds, self.joys, self.poses, self.collisions, self.done = [], [], [], [], []
        rospy.Subscriber("cmd_vel", Twist, self.store(self.cmds), queue_size=100)
        rospy.Subscriber("joy", Joy, self.store(self.joys), queue_size=100)

    def store(self, where):
        def cb(msg):
            with self.lock:
                where.append(msg)
        return cb

    def wait_for(self, condition, timeout):
        deadline = rospy.Time.now() + rospy.Duration(timeout)
        while rospy.Time.now() < deadline and not rospy.is_shutdown():
            with self.lock:
                if condition():
                    return True
            rospy.sleep(0.02)
        with self.lock:
            return bool(condition())

    def test_scenario(self):
        getattr(self, "scenario_" + rospy.get_param("~scenario"))()

    def scenario_joystick(self):
        dev = rospy.get_param("~dev")
        os.mkfifo(dev)
        fd = os.open(dev, os.O_RDWR)
        try:
            os.write(fd, event(0, AXIS | INIT, 0) + event(0, AXIS | INIT, 1)
                     + event(0, BUTTON | INIT, 4))
            self.assertTrue(self.wait_for(lambda: self.joys, 15.0), "joy_node published nothing")
            # stick forward and left, dead-man not held: no motion commanded
            os.write(fd, event(-32767, AXIS, 1) + event(-16384, AXIS, 0))
            self.assertTrue(self.wait_for(lambda: self.joys[-1].axes[1] > 0.99, 5.0))
            rospy.sleep(0.3)
            with self.lock:
                self.assertFalse(self.cmds, "moved without the dead-man")
            os.write(fd, event(1, BUTTON, 4))
            self.assertTrue(self.wait_for(lambda: self.cmds, 5.0))
            cmd = self.cmds[-1]
            self.assertAlmostEqual(cmd.linear.x, 0.3, delta=1e-6)
            dz = 0.05 * 32767
            self.assertAlmostEqual(cmd.angular.z, 0.8 * (16384 - dz) / (32767 - dz), delta=1e-4)
            # autorepeat keeps commands coming while held (the firmware watchdog stays fed)
            n = len(self.cmds)
            rospy.sleep(0.5)
            self.assertGreater(len(self.cmds), n + 3)
            # release: exactly one zero twist, then silence
            os.write(fd, event(0, BUTTON, 4))
            self.assertTrue(self.wait_for(lambda: self.cmds[-1].linear.x == 0.0, 5.0))
            rospy.sleep(0.5)
            with self.lock:
                zeros = [c for c in self.cmds if c.linear.x == 0.0 and c.angular.z == 0.0]
            self.assertEqual(len(zeros), 1)
            # hold again, then the device disappears: joy_node releases everything -> zero
            os.write(fd, event(1, BUTTON, 4))
            self.assertTrue(self.wait_for(lambda: self.cmds[-1].linear.x > 0.29, 5.0))
        finally:
            os.close(fd)
            os.unlink(dev)
        self.assertTrue(self.wait_for(lambda: self.cmds[-1].linear.x == 0.0, 5.0),
                        "no stop when the joystick vanished")

    def scenario_operator(self):
        rpm_pub = rospy.Publisher("sim/wheel_rpm", Vector3Stamped, queue_size=10)
        rospy.Subscriber("base_pose_ground_truth", Odometry, self.store(self.poses), queue_size=10)
        rospy.Subscriber("sim/collision", Bool, self.store(self.collisions), queue_size=10)
        rospy.Subscriber("scripted_operator/done", Bool, self.store(self.done), queue_size=10)
        self.assertTrue(self.wait_for(lambda: self.poses, 30.0))

        def bridge(_event):
            with self.lock:
                cmd = self.cmds[-1] if self.cmds else Twist()
            k = 60.0 / (math.pi * D)
            msg = Vector3Stamped()
            msg.header.stamp = rospy.Time.now()
            msg.vector.x = (cmd.linear.x - 0.5 * L * cmd.angular.z) * k
            msg.vector.y = (cmd.linear.x + 0.5 * L * cmd.angular.z) * k
            rpm_pub.publish(msg)
        timer = rospy.Timer(rospy.Duration(0.02), bridge)
        self.assertTrue(self.wait_for(lambda: self.done and self.done[-1].data, 70.0),
                        "tour not completed")
        timer.shutdown()
        p = self.poses[-1].pose.pose.position
        self.assertLess(math.hypot(p.x - 0.0, p.y + 1.2), 0.15 + 0.05)
        self.assertFalse(any(c.data for c in self.collisions), "collided during the tour")
        self.assertEqual(self.cmds[-1].linear.x, 0.0)


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "teleop_test", TeleopTest)
