#!/usr/bin/python3
"""rostest client of the simulated hardware path firmware_sim <-pty-> serial_node -> base_controller.

~scenario: 'arc'    cmd_vel (0.1 m/s, 0.2 rad/s) for 5 s, then zero: odom ends within 5 % of the
                    commanded arc (expected pose computed here in closed form);
           'simtime' use_sim_time with /clock published here from t = 1000 s: rpm and
                    sim/wheel_rpm follow the simulated clock and stop while it is paused;
           'replug' the pty is pulled (firmware_sim/unplug) and plugged back: rpm stops, then
                    rpm and the cmd_vel path come back without restarting any node.
"""
import math
import time
import threading
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

from diffbot_base.conversions import quaternion_to_yaw
from diffbot_base.geometry import relative

PKG = "diffbot_base"
V, OMEGA, DURATION = 0.1, 0.2, 5.0


class HardwareLinkTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("hardware_link_test")
        cls.clock_running = threading.Event()
        if rospy.get_param("/use_sim_time", False):
            cls.clock_running.set()
            threading.Thread(target=cls.publish_clock, daemon=True).start()
        cls.lock = threading.Lock()
        cls.odom = None
        cls.rpms = []
        cls.truth = []
        cls.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=10)
        rospy.Subscriber("odom", Odometry, cls.on_odom, queue_size=10)
        rospy.Subscriber("rpm", Vector3Stamped, cls.on_rpm, queue_size=50)
        rospy.Subscriber("sim/wheel_rpm", Vector3Stamped, cls.on_truth, queue_size=100)
        cls.setpoints = []
        rospy.Subscriber("rpm_setpoint", Vector3Stamped,
                         lambda m: cls.setpoints.append((rospy.get_time(), m.vector)), queue_size=50)

    @classmethod
    def publish_clock(cls):
        """Simulated time from 1000 s at wall speed, in 10 ms steps, paused while the event is clear."""
        pub = rospy.Publisher("/clock", Clock, queue_size=10)
        sim = 1000.0
        while not rospy.core.is_shutdown():
            time.sleep(0.01)
            if cls.clock_running.is_set():
                sim += 0.01
                pub.publish(Clock(clock=rospy.Time.from_sec(sim)))

    @classmethod
    def on_odom(cls, msg):
        with cls.lock:
            cls.odom = msg

    @classmethod
    def on_rpm(cls, msg):
        with cls.lock:
            cls.rpms.append((rospy.get_time(), msg.vector.x, msg.vector.y, msg.vector.z,
                             msg.header.stamp.to_sec()))

    @classmethod
    def on_truth(cls, msg):
        with cls.lock:
            cls.truth.append((rospy.get_time(), msg.header.stamp.to_sec(), msg.vector.x,
                              msg.vector.y))

    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout      # wall time: the sim clock may jump or pause
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.05)
        self.fail(f"timed out after {timeout} s waiting for {what}")

    def command(self, v, omega, duration):
        twist = Twist()
        twist.linear.x, twist.angular.z = v, omega
        rate = rospy.Rate(20)          # move_base's controller_frequency
        end = rospy.get_time() + duration
        while rospy.get_time() < end and not rospy.is_shutdown():
            self.cmd_pub.publish(twist)
            rate.sleep()

    def test_scenario(self):
        self.wait_for(lambda: self.odom is not None and len(self.rpms) >= 3, 30.0,
                      "odom and rpm from the simulated firmware")
        self.wait_for(lambda: self.cmd_pub.get_num_connections() > 0, 10.0, "serial_node on cmd_vel")
        getattr(self, "run_" + rospy.get_param("~scenario"))()

    def run_arc(self):
        with self.lock:
            start = self.odom.pose.pose
        start = (start.position.x, start.position.y, quaternion_to_yaw(start.orientation))
        began = rospy.get_time()
        self.command(V, OMEGA, DURATION)
        ended = rospy.get_time()
        self.command(0.0, 0.0, 0.3)
        # stopped: rpm back to zero
        self.wait_for(lambda: all(r[1] == 0.0 and r[2] == 0.0 for r in self.rpms[-3:]), 10.0,
                      "the wheels to stop")
        rospy.sleep(0.5)
        with self.lock:
            pose = self.odom.pose.pose
        # pose relative to the start, in the start frame
        rx, ry, dyaw = relative(start, (pose.position.x, pose.position.y, quaternion_to_yaw(pose.orientation)))
        arc_len, turn = V * DURATION, OMEGA * DURATION
        radius = V / OMEGA
        ex, ey = radius * math.sin(turn), radius * (1.0 - math.cos(turn))
        err = math.hypot(rx - ex, ry - ey)
        rospy.loginfo("arc: odom (%.4f, %.4f, %.4f) expected (%.4f, %.4f, %.4f), error %.4f m",
                      rx, ry, dyaw, ex, ey, turn, err)
        self.assertLess(err, 0.05 * arc_len)
        self.assertLess(abs(dyaw - turn), 0.05 * turn)
        # every control loop's sample reaches ROS: the rpm messages' wheel travel equals that of the
        # true wheel speeds (sim/wheel_rpm) over the same window, and no loop is missing
        stopped = rospy.get_time()
        with self.lock:
            samples = [r for r in self.rpms if began - 0.5 <= r[4] <= stopped]
            truth_w = [t for t in self.truth if began - 0.5 <= t[1] <= stopped]
        travel_rpm = sum((r[1] + r[2]) / 2.0 * r[3] for r in samples)
        travel_truth = sum((a[2] + a[3]) / 2.0 * (b[1] - a[1]) for a, b in zip(truth_w, truth_w[1:]))
        rospy.loginfo("arc: wheel travel from rpm %.2f, from the true speeds %.2f (rpm x s)",
                      travel_rpm, travel_truth)
        self.assertAlmostEqual(travel_rpm, travel_truth, delta=0.02 * abs(travel_truth) + 0.5)
        gaps = [b[4] - a[4] for a, b in zip(samples, samples[1:])]
        self.assertLess(max(gaps), 0.25, "rpm samples missing: a gap of %.2f s" % max(gaps))
        # the world simulator's input: true wheel speeds on sim/wheel_rpm (nominally 50 Hz)
        with self.lock:
            truth = [t for t in self.truth if began + 2.0 <= t[0] <= ended]
            measured = [r for r in self.rpms if began + 2.0 <= r[0] <= ended]
        self.assertGreater(len(truth), 5 * len(measured) / 2, "sim/wheel_rpm slower than 25 Hz")
        for stamp_now, stamp, _, _ in truth:
            self.assertAlmostEqual(stamp, stamp_now, delta=1.0)
        left, right = (0.1 - 0.115 * 0.2) * 60 / (math.pi * 0.1), (0.1 + 0.115 * 0.2) * 60 / (math.pi * 0.1)
        mean_l = sum(t[2] for t in truth) / len(truth)
        mean_r = sum(t[3] for t in truth) / len(truth)
        self.assertAlmostEqual(mean_l, left, delta=0.05 * left)
        self.assertAlmostEqual(mean_r, right, delta=0.05 * right)
        # rpm stamps come from the device clock synchronised to ROS time
        for received, _, _, _, stamp in measured:
            self.assertAlmostEqual(stamp, received, delta=0.5)
        # the firmware's set-point echo (float32 on the wire, as from the AVR)
        during = [v for t, v in self.setpoints if began + 1.0 <= t <= ended]
        self.assertTrue(during)
        for v in during:
            self.assertAlmostEqual(v.x, left, delta=1e-4)
            self.assertAlmostEqual(v.y, right, delta=1e-4)
            self.assertEqual(v.z, 0.0)

    def run_simtime(self):
        with self.lock:
            stamp = self.rpms[-1]
            truth = self.truth[-1]
        now = rospy.get_time()
        self.assertLess(now, 2000.0)                          # we are on the simulated clock
        self.assertAlmostEqual(truth[1], now, delta=1.0)      # sim/wheel_rpm stamped in sim time
        self.assertAlmostEqual(stamp[3], 0.1, delta=0.02)     # dt of the 100 ms loop
        self.clock_running.clear()                            # pause the simulation
        time.sleep(0.5)
        with self.lock:
            n = len(self.rpms)
        time.sleep(1.5)
        with self.lock:
            self.assertEqual(len(self.rpms), n, "firmware_sim ran on with the clock paused")
        self.clock_running.set()
        self.wait_for(lambda: len(self.rpms) > n + 3, 20.0, "rpm after the clock resumed")

    def run_replug(self):
        unplug = rospy.ServiceProxy("firmware_sim/unplug", SetBool)
        unplug.wait_for_service(10.0)
        self.assertTrue(unplug(True).success)
        rospy.sleep(0.5)
        with self.lock:
            n = len(self.rpms)
        rospy.sleep(1.5)
        with self.lock:
            self.assertEqual(len(self.rpms), n, "rpm kept arriving with the cable pulled")
        self.assertTrue(unplug(False).success)
        back = rospy.get_time()
        self.wait_for(lambda: len(self.rpms) > n + 2, 15.0, "rpm after plugging back")
        rospy.loginfo("replug: rpm back %.2f s after the port reappeared", self.rpms[n][0] - back)
        # the cmd_vel direction works again too (device ids renegotiated)
        thread = threading.Thread(target=self.command, args=(0.2, 0.0, 3.0), daemon=True)
        thread.start()
        self.wait_for(lambda: len(self.rpms) > n and self.rpms[-1][1] > 5.0, 10.0,
                      "wheels turning after a cmd_vel sent over the restored link")
        thread.join()


if __name__ == "__main__":
    rostest.rosrun(PKG, "hardware_link", HardwareLinkTest)
