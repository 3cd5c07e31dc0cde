#!/usr/bin/python3
"""Fault suite: /clock jumps back from 100 s to 10 s while base_controller integrates rpm."""
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock, Log


class TimeJumpFault(unittest.TestCase):
    def test_time_jump_back(self):
        rospy.init_node("faults_time_jump_test")
        clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        rpm_pub = rospy.Publisher("rpm", Vector3Stamped, queue_size=10)
        odoms, logs = [], []
        rospy.Subscriber("odom", Odometry, lambda m: odoms.append(m), queue_size=100)
        rospy.Subscriber("/rosout", Log, lambda m: logs.append(m), queue_size=100)
        sim = {"t": 100.0}
        stop = threading.Event()

        def clock_loop():   # 1x simulated time at 100 Hz, wall-clock paced
            while not stop.is_set():
                clock_pub.publish(Clock(clock=rospy.Time.from_sec(sim["t"])))
                sim["t"] += 0.01
                time.sleep(0.01)

        threading.Thread(target=clock_loop, daemon=True).start()

        def drive(seconds):
            end = time.time() + seconds
            while time.time() < end:
                msg = Vector3Stamped()
                msg.header.stamp = rospy.Time.from_sec(sim["t"])
                msg.vector.x = msg.vector.y = 30.0
                msg.vector.z = 0.1
                rpm_pub.publish(msg)
                time.sleep(0.1)

        deadline = time.time() + 20
        while time.time() < deadline and (rpm_pub.get_num_connections() == 0 or not odoms):
            time.sleep(0.1)
        drive(2.0)
        before = odoms[-1]
        self.assertGreater(before.header.stamp.to_sec(), 100.0)
        x_before = before.pose.pose.position.x
        self.assertGreater(x_before, 0.0)
        sim["t"] = 10.0                           # the bag loops
        n = len(odoms)
        drive(3.0)
        stop.set()
        after = [m for m in odoms[n:] if m.header.stamp.to_sec() < 50.0]
        self.assertTrue(after, "no odometry with the new stamps after the time jump")
        self.assertGreaterEqual(after[0].pose.pose.position.x, x_before - 1e-9)   # odom continuous
        self.assertGreater(after[-1].pose.pose.position.x, x_before)             # still integrating
        self.assertTrue(any("time jumped back" in m.msg for m in logs), "no log line about the jump")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_time_jump_test", TimeJumpFault)
