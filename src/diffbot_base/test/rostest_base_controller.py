#!/usr/bin/python3
"""rostest client for base_controller: feeds rpm sequences, checks odom and tf against the exact arc.

Expected poses are closed-form circle arcs computed here (not by the library under test).
Private params: ~scenario (default | imu | scales), ~alpha (imu scenario).
"""
import math
import threading
import unittest

import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3, Vector3Stamped
from nav_msgs.msg import Odometry

from diffbot_base.conversions import quaternion_to_yaw as yaw_of
from diffbot_base.geometry import as_tuple, compose, wrap_angle
from diffbot_base.ros.tf import transform_to_pose2d

PKG = "diffbot_base"
D, L = 0.1, 0.23
DT = 0.1
TOL = 1e-6


def rpm_for(speed):
    return speed * 60.0 / (math.pi * D)


def after_arc(pose, ds, dyaw):
    """Pose after a constant-curvature move of length ds turning by dyaw, from pose (x, y, yaw)."""
    if dyaw == 0.0:
        lx, ly = ds, 0.0
    else:
        r = ds / dyaw
        lx, ly = r * math.sin(dyaw), r * (1.0 - math.cos(dyaw))
    return as_tuple(compose(pose, (lx, ly, dyaw)))


class BaseControllerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("base_controller_test")
        cls.scenario = rospy.get_param("~scenario", "default")
        cls.lock = threading.Lock()
        cls.odoms = []
        cls.rpm_pub = rospy.Publisher("rpm", Vector3Stamped, queue_size=100)
        cls.gyro_pub = rospy.Publisher("gyro", Vector3, queue_size=10)
        rospy.Subscriber("odom", Odometry, cls.on_odom, queue_size=100)
        cls.diagnostics = []
        rospy.Subscriber("/diagnostics", DiagnosticArray, lambda m: cls.diagnostics.extend(m.status))
        cls.gyro_value = None
        threading.Thread(target=cls.gyro_loop, daemon=True).start()
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        deadline = rospy.Time.now() + rospy.Duration(20.0)
        while (cls.rpm_pub.get_num_connections() == 0 or not cls.odoms) and rospy.Time.now() < deadline:
            rospy.sleep(0.05)

    @classmethod
    def gyro_loop(cls):
        """A gyro at 50 Hz once a value is set (use_imu needs a live gyro)."""
        rate = rospy.Rate(50)
        while not rospy.is_shutdown():
            if cls.gyro_value is not None:
                cls.gyro_pub.publish(Vector3(0.0, 0.0, cls.gyro_value))
            rate.sleep()

    @classmethod
    def on_odom(cls, msg):
        with cls.lock:
            cls.odoms.append(msg)

    # helpers --------------------------------------------------------------------------------
    def latest(self):
        with self.lock:
            return self.odoms[-1]

    def pose_of(self, msg):
        p = msg.pose.pose
        return p.position.x, p.position.y, yaw_of(p.orientation)

    def close(self, a, b, tol=TOL):
        return abs(a[0] - b[0]) < tol and abs(a[1] - b[1]) < tol and abs(wrap_angle(a[2] - b[2])) < tol

    def send(self, rpm_left, rpm_right, n, dt=DT):
        for _ in range(n):
            msg = Vector3Stamped()
            msg.header.stamp = rospy.Time.now()
            msg.vector.x, msg.vector.y, msg.vector.z = rpm_left, rpm_right, dt
            self.rpm_pub.publish(msg)
            rospy.sleep(0.02)

    def drive(self, rpm_left, rpm_right, n, expected, v=None, omega=None, slipping=False):
        """Send n messages and wait for odom to reach `expected`; check twist and tf there."""
        with self.lock:
            start = len(self.odoms)
        self.send(rpm_left, rpm_right, n)
        deadline = rospy.Time.now() + rospy.Duration(3.0)
        match = None
        while match is None and rospy.Time.now() < deadline:
            with self.lock:
                new = self.odoms[start:]
            match = next((m for m in new if self.close(self.pose_of(m), expected)), None)
            rospy.sleep(0.05)
        got = self.pose_of(self.latest())
        self.assertIsNotNone(match, "odom never reached %s (latest %s)" % (expected, got))
        if v is not None:
            self.assertAlmostEqual(match.twist.twist.linear.x, v, delta=TOL)
        if omega is not None:
            self.assertAlmostEqual(match.twist.twist.angular.z, omega, delta=TOL)
        self.assertEqual(match.header.frame_id, "odom")
        self.assertEqual(match.child_frame_id, "base_link")
        # moving covariance (thesis): x 1e-3, yaw 1e3; x and y x1000 while a wheel slips
        self.assertAlmostEqual(match.pose.covariance[0], 1.0 if slipping else 1e-3, delta=1e-12)
        self.assertEqual(match.pose.covariance[35], 1e3)
        self.assertEqual(match.twist.covariance[35], 1e3)
        # tf carries the same pose as odom
        t = self.tf_buffer.lookup_transform("odom", "base_link", match.header.stamp, rospy.Duration(1.0))
        tf_pose = transform_to_pose2d(t)
        self.assertTrue(self.close(tf_pose, self.pose_of(match), 1e-9), "tf %s != odom %s" % (tf_pose, expected))
        return self.pose_of(match)

    def wait_stale(self):
        rospy.sleep(1.0)
        return self.latest()

    # the scenarios --------------------------------------------------------------------------
    def test_scenario(self):
        self.assertTrue(self.odoms, "base_controller published no odom")
        getattr(self, "scenario_" + self.scenario)()

    def scenario_default(self):
        pose = self.pose_of(self.latest())
        self.assertTrue(self.close(pose, (0.0, 0.0, 0.0)))
        # straight: 1 s at 60 rpm = pi * 0.1 m
        v = 0.1 * math.pi
        pose = self.drive(60.0, 60.0, 10, after_arc(pose, v * 1.0, 0.0), v=v, omega=0.0)
        # quarter circle to the left, radius 0.5 m, in 2 s
        R, omega = 0.5, math.pi / 4
        pose = self.drive(rpm_for((R - L / 2) * omega), rpm_for((R + L / 2) * omega), 20,
                          after_arc(pose, R * math.pi / 2, math.pi / 2), v=R * omega, omega=omega)
        # spin in place counter-clockwise at 1 rad/s for 1 s
        rim = 0.5 * L
        pose = self.drive(-rpm_for(rim), rpm_for(rim), 10, after_arc(pose, 0.0, 1.0), v=0.0, omega=1.0)
        # reverse at 30 rpm for 1 s
        pose = self.drive(-30.0, -30.0, 10, after_arc(pose, -0.05 * math.pi, 0.0), v=-0.05 * math.pi)
        # reversing with the left wheel faster: the heading turns counter-clockwise
        pose = self.drive(-20.0, -10.0, 10, after_arc(pose, -0.025 * math.pi, (0.1 * math.pi * (-10 + 20) / 60) / L))

        # at rest the covariance is tight
        self.send(0.0, 0.0, 1)
        rospy.sleep(0.5)
        rest = self.latest()
        self.assertEqual(rest.pose.covariance[0], 1e-9)
        self.assertEqual(rest.pose.covariance[7], 1e-3)
        self.assertEqual(rest.pose.covariance[35], 1e-9)
        self.assertEqual(rest.twist.covariance[0], 1e-9)
        self.assertTrue(self.close(self.pose_of(rest), pose))

        # NaN, inf and absurd rpm (beyond 2 x 120) are rejected: pose unchanged, node alive
        for bad in ((float("nan"), 10.0), (10.0, float("inf")), (300.0, 300.0), (-250.0, 0.0)):
            self.send(bad[0], bad[1], 3)
        self.send(50.0, 50.0, 1, dt=-0.1)   # negative dt
        rospy.sleep(0.5)
        count = len(self.odoms)
        self.assertTrue(self.close(self.pose_of(self.latest()), pose))
        rospy.sleep(0.5)
        self.assertGreater(len(self.odoms), count, "base_controller stopped publishing after bad input")

        # stale input: a moving stream that stops -> zero twist within 0.5 s, pose held
        self.send(40.0, 40.0, 3)
        rospy.sleep(0.15)
        self.assertGreater(self.latest().twist.twist.linear.x, 0.0)
        stale = self.wait_stale()
        self.assertEqual(stale.twist.twist.linear.x, 0.0)
        self.assertEqual(stale.twist.twist.angular.z, 0.0)
        held = self.pose_of(stale)
        rospy.sleep(0.5)
        self.assertTrue(self.close(self.pose_of(self.latest()), held, 1e-12))

        # the bursts above leave gaps while the wheels turn: a moving robot's pose is never
        # re-published at a later stamp (tf would stop and then jump by the motion in the gap)
        with self.lock:
            odoms = list(self.odoms)
        repeats = [(a.header.stamp.to_sec(), b.header.stamp.to_sec()) for a, b in zip(odoms, odoms[1:])
                   if b.header.stamp > a.header.stamp and self.close(self.pose_of(a), self.pose_of(b), 1e-12)
                   and (b.twist.twist.linear.x != 0.0 or b.twist.twist.angular.z != 0.0)]
        self.assertEqual(repeats, [], "a moving pose was re-stamped (stamps %s)" % repeats[:3])

    def scenario_imu(self):
        alpha = rospy.get_param("~alpha")
        gyro = 0.2
        BaseControllerTest.gyro_value = gyro
        rospy.sleep(1.0)                         # make sure the node holds the gyro value
        pose = self.pose_of(self.latest())
        # wheels straight, gyro turning: heading changes only through the gyro share
        ds = 0.1 * math.pi
        dyaw = (1 - alpha) * gyro * 1.0
        pose = self.drive(60.0, 60.0, 10, after_arc(pose, ds, dyaw), v=ds, omega=dyaw)
        # wheels spin at 1 rad/s, gyro 0.2 rad/s: blended heading, and a slip (0.8 rad/s > 0.3)
        rim = 0.5 * L
        dyaw = alpha * 1.0 + (1 - alpha) * gyro
        self.drive(-rpm_for(rim), rpm_for(rim), 10, after_arc(pose, 0.0, dyaw), omega=dyaw, slipping=True)
        rospy.sleep(1.5)
        warnings = [s for s in self.diagnostics if s.name == "base_controller: odometry"
                    and s.level == DiagnosticStatus.WARN and s.message == "wheel slip"]
        self.assertTrue(warnings, "no wheel-slip diagnostic")

    def scenario_scales(self):
        pose = self.pose_of(self.latest())
        pose = self.drive(60.0, 60.0, 10, after_arc(pose, 1.1 * 0.1 * math.pi, 0.0), v=1.1 * 0.1 * math.pi)
        pose = self.drive(-60.0, -60.0, 10, after_arc(pose, -0.9 * 0.1 * math.pi, 0.0))
        rim = 0.5 * L
        pose = self.drive(-rpm_for(rim), rpm_for(rim), 10, after_arc(pose, 0.0, 1.2), omega=1.2)
        self.drive(rpm_for(rim), -rpm_for(rim), 10, after_arc(pose, 0.0, -0.8), omega=-0.8)


if __name__ == "__main__":
    rostest.rosrun(PKG, "base_controller", BaseControllerTest)
