#!/usr/bin/python3
"""rostest client for the simulated robot (sim.launch base:=false): drives sim/wheel_rpm like
firmware_sim, watches base_pose_ground_truth, sim/collision and scan.

Private params: ~scenario (collision_obstacle | cmd_vel | firmware_stall | slip | scan_truth),
~world (scan_truth: the yaml).
"""
import math
import threading
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool
from std_srvs.srv import Empty
from visualization_msgs.msg import Marker, MarkerArray

from diffbot_base.conversions import quaternion_to_yaw as yaw_of
from diffbot_base.geometry import transform_points

D = 0.1


def rpm_for(speed):
    return speed * 60.0 / (math.pi * D)


class SimTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("sim_test")
        cls.lock = threading.Lock()
        cls.poses, cls.scans, cls.collisions, cls.obstacle_sets = [], [], [], []
        cls.rpm_pub = rospy.Publisher("sim/wheel_rpm", Vector3Stamped, queue_size=10)
        cls.obstacle_pub = rospy.Publisher("sim/obstacle", Marker, queue_size=10)
        rospy.Subscriber("base_pose_ground_truth", Odometry, cls.on(cls.poses), queue_size=100)
        rospy.Subscriber("scan", LaserScan, cls.on(cls.scans), queue_size=10)
        rospy.Subscriber("sim/collision", Bool, cls.on(cls.collisions), queue_size=10)
        rospy.Subscriber("sim/obstacles", MarkerArray, cls.on(cls.obstacle_sets), queue_size=10)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.wait_for(lambda: cls.poses and cls.scans, 40.0)

    @classmethod
    def on(cls, store):
        def callback(msg):
            with cls.lock:
                store.append(msg)
                del store[:-200]
        return callback

    @classmethod
    def wait_for(cls, condition, timeout):
        deadline = rospy.Time.now() + rospy.Duration(timeout)
        while not rospy.is_shutdown() and rospy.Time.now() < deadline:
            with cls.lock:
                if condition():
                    return True
            rospy.sleep(0.05)
        with cls.lock:
            return bool(condition())

    def latest(self, store):
        with self.lock:
            return store[-1]

    def pose(self):
        p = self.latest(self.poses).pose.pose
        return p.position.x, p.position.y, yaw_of(p.orientation)

    def drive(self, rpm_left, rpm_right, seconds):
        end = rospy.Time.now() + rospy.Duration(seconds)
        while rospy.Time.now() < end and not rospy.is_shutdown():
            msg = Vector3Stamped()
            msg.header.stamp = rospy.Time.now()
            msg.vector.x, msg.vector.y = rpm_left, rpm_right
            self.rpm_pub.publish(msg)
            rospy.sleep(0.02)

    def fresh_scan(self):
        """A scan taken after now (the sensor has seen the current state)."""
        after = rospy.Time.now() + rospy.Duration(0.2)
        self.assertTrue(self.wait_for(lambda: self.scans[-1].header.stamp > after, 10.0),
                        "no fresh scan")
        return self.latest(self.scans)

    def front(self, scan, half_width=0.1):
        r = np.array(scan.ranges)
        a = scan.angle_min + scan.angle_increment * np.arange(r.size)
        sel = np.abs(a) < half_width
        return np.nanmin(np.where(np.isfinite(r[sel]), r[sel], np.nan))

    def test_scenario(self):
        self.assertTrue(self.poses, "sim_world published no ground truth")
        self.assertTrue(self.scans, "no scan from kinect_sim -> depthimage_to_laserscan")
        getattr(self, "scenario_" + rospy.get_param("~scenario"))()

    # --------------------------------------------------------------------------------------
    def scenario_collision_obstacle(self):
        scan = self.fresh_scan()
        self.assertEqual(scan.header.frame_id, "camera_depth_frame")
        x0, y0, _ = self.pose()
        self.assertAlmostEqual(x0, 0.0, delta=1e-6)
        # test_room: the wall ahead (+x) has its face at x = 4.0; the camera is 0.10 m ahead
        # of base_link, and the pillar at (2.5, 1.0) is off to the left
        wall = self.front(scan)
        self.assertAlmostEqual(wall, 4.0 - 0.10, delta=0.08)

        # a person steps in 1.5 m ahead: the scan sees it (the obstacle service of exp. 3)
        m = Marker()
        m.header.frame_id = "map"
        m.ns, m.id, m.type, m.action = "person", 1, Marker.CYLINDER, Marker.ADD
        m.pose.position.x, m.pose.orientation.w = 1.5, 1.0
        m.scale.x, m.scale.y, m.scale.z = 0.4, 0.4, 1.7
        self.obstacle_pub.publish(m)
        self.assertTrue(self.wait_for(lambda: len(self.obstacle_sets[-1].markers) == 2, 10.0))
        scan = self.fresh_scan()
        self.assertAlmostEqual(self.front(scan), 1.5 - 0.2 - 0.10, delta=0.05)
        # the person leaves (service): the wall is back
        rospy.ServiceProxy("sim/clear_obstacles", Empty)()
        scan = self.fresh_scan()
        self.assertAlmostEqual(self.front(scan), 4.0 - 0.10, delta=0.08)

        # drive at 0.4 m/s towards the wall for up to 15 s: the robot stops at it
        with self.lock:
            self.collisions[:] = [c for c in self.collisions if c.data]
        self.drive(rpm_for(0.4), rpm_for(0.4), 12.0)
        self.assertTrue(self.wait_for(lambda: self.collisions and self.collisions[-1].data, 5.0),
                        "no collision reported")
        x, y, yaw = self.pose()
        # footprint front (x + 0.15) at the wall face, within one 100 Hz step
        self.assertLess(x + 0.15, 4.0)
        self.assertGreater(x + 0.15, 4.0 - 0.02)
        self.assertAlmostEqual(self.latest(self.poses).twist.twist.linear.x, 0.0, delta=1e-9)
        # backing away frees it and the report clears
        self.drive(-rpm_for(0.2), -rpm_for(0.2), 1.0)
        self.assertTrue(self.wait_for(lambda: not self.collisions[-1].data, 5.0))
        self.assertLess(self.pose()[0], x - 0.05)

    def scenario_cmd_vel(self):
        odoms, wheels = [], []
        rospy.Subscriber("odom", Odometry, lambda m: odoms.append(m), queue_size=50)
        rospy.Subscriber("sim/wheel_rpm", Vector3Stamped, lambda m: wheels.append(m), queue_size=50)
        cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        import os
        import rospkg
        base = rospkg.RosPack().get_path("diffbot_base")
        if not os.path.exists(os.path.join(base, "nodes", "firmware_sim")):
            rospy.logwarn("sim_cmd_vel SKIPPED: no firmware_sim in diffbot_base (issue 3)")
            self.skipTest("diffbot_base has no firmware_sim yet (issue 3): the chain cannot run")
        self.assertTrue(self.wait_for(lambda: odoms and wheels, 30.0),
                        "no odom / sim/wheel_rpm: is firmware_sim in base.launch sim:=true?")
        x0, y0, _ = self.pose()
        o0 = odoms[-1].pose.pose.position
        end = rospy.Time.now() + rospy.Duration(4.0)
        while rospy.Time.now() < end:
            cmd = Twist()
            cmd.linear.x = 0.2
            cmd_pub.publish(cmd)
            rospy.sleep(0.05)           # 20 Hz, move_base's controller_frequency
        moving = self.latest(self.poses).twist.twist.linear.x
        for _ in range(10):
            cmd_pub.publish(Twist())
            rospy.sleep(0.1)
        rospy.sleep(1.5)
        x, y, _ = self.pose()
        o = odoms[-1].pose.pose.position
        true_dist, odom_dist = math.hypot(x - x0, y - y0), math.hypot(o.x - o0.x, o.y - o0.y)
        rospy.loginfo("cmd_vel 0.2 m/s for 4 s: ground truth %.3f m (speed %.3f), odometry %.3f m",
                      true_dist, moving, odom_dist)
        self.assertGreater(moving, 0.15)
        self.assertGreater(true_dist, 0.5)
        self.assertLess(true_dist, 1.0)
        # no slip: odometry follows the ground truth (encoder quantisation only). This caught
        # firmware_sim dropping the rpm samples of loops run on a cmd_vel (10-25 % of a drive).
        self.assertLess(abs(true_dist - odom_dist), 0.015 * true_dist)
        self.assertAlmostEqual(self.latest(self.poses).twist.twist.linear.x, 0.0, delta=1e-3)
        self.assertTrue(self.fresh_scan().ranges)

    def scenario_firmware_stall(self):
        """firmware_sim frozen (SIGSTOP, as a starved process on a loaded machine) for 0.8 s,
        five times, during a turn: sim_world's clock waits for its wheel speeds (~wheel_sync),
        so the encoders (odometry) and the wheels that move the world (ground truth) still
        agree. Measured: with ~wheel_sync 0 this fails (see docs/simulation.md)."""
        import os
        import signal
        import time
        import xmlrpc.client
        import rosgraph
        odoms = []
        rospy.Subscriber("odom", Odometry, lambda m: odoms.append(m), queue_size=50)
        cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.assertTrue(self.wait_for(lambda: odoms, 30.0), "no odom from base_controller")
        uri = rosgraph.Master(rospy.get_name()).lookupNode("/firmware_sim")
        _code, _msg, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = 0.05, 0.5
        turned = {"truth": [], "odom": []}

        def sample():
            turned["truth"].append(self.pose()[2])
            turned["odom"].append(yaw_of(odoms[-1].pose.pose.orientation))

        def drive_wall(seconds, frozen):
            end = time.monotonic() + seconds      # wall time: a held clock must not hold us
            while time.monotonic() < end:
                cmd_pub.publish(cmd)
                if not frozen:
                    sample()
                time.sleep(0.05)
        try:
            drive_wall(1.0, False)
            for _ in range(5):
                os.kill(pid, signal.SIGSTOP)
                drive_wall(0.8, True)
                os.kill(pid, signal.SIGCONT)
                drive_wall(1.0, False)
        finally:
            os.kill(pid, signal.SIGCONT)
        for _ in range(10):
            cmd_pub.publish(Twist())
            time.sleep(0.1)
        time.sleep(1.5)
        sample()
        truth = np.unwrap(turned["truth"])
        odom = np.unwrap(turned["odom"])
        true_turn, odom_turn = truth[-1] - truth[0], odom[-1] - odom[0]
        rospy.loginfo("firmware_stall: turned %.3f rad in truth, %.3f rad by odometry",
                      true_turn, odom_turn)
        self.assertGreater(true_turn, 1.5)
        self.assertLess(abs(true_turn - odom_turn), 0.05)

    def scenario_slip(self):
        odoms = []
        rospy.Subscriber("odom", Odometry, lambda m: odoms.append(m), queue_size=50)
        rpm_pub = rospy.Publisher("rpm", Vector3Stamped, queue_size=10)
        self.assertTrue(self.wait_for(lambda: odoms, 20.0), "no odom from base_controller")
        x0, y0, yaw0 = self.pose()
        rpm = rpm_for(0.2)
        tick = [0]

        def encoder_report(_event):          # the firmware's 10 Hz rpm report
            msg = Vector3Stamped()
            msg.header.stamp = rospy.Time.now()
            msg.vector.x, msg.vector.y, msg.vector.z = rpm, rpm, 0.1
            rpm_pub.publish(msg)
            tick[0] += 1
        timer = rospy.Timer(rospy.Duration(0.1), encoder_report)
        self.drive(rpm, rpm, 8.0)
        timer.shutdown()
        self.drive(0.0, 0.0, 1.0)
        odom = odoms[-1].pose.pose
        x, y, yaw = self.pose()
        odom_dist = math.hypot(odom.position.x, odom.position.y)
        true_dist = math.hypot(x - x0, y - y0)
        rospy.loginfo("slip: %d reports, odometry %.3f m, ground truth %.3f m, heading %.4f rad",
                      tick[0], odom_dist, true_dist, yaw - yaw0)
        self.assertGreater(odom_dist, 1.2)
        # the ground loses 3 +- 3 % of the wheel travel: odometry overestimates
        self.assertGreater(odom_dist - true_dist, 0.01 * odom_dist)
        self.assertLess(odom_dist - true_dist, 0.15 * odom_dist)
        self.assertGreater(abs(yaw - yaw0), 1e-4)      # unequal slip turns the robot

    def scenario_scan_truth(self):
        from diffbot_nav_py.grid import raycast
        from diffbot_nav_py.mapio import load_map
        world = load_map(rospy.get_param("~world"))
        occupied = world.occupied | world.unknown
        for turn in (0.0, 1.5):
            if turn:
                rim = 0.5 * 0.23 * 0.5
                self.drive(-rpm_for(rim), rpm_for(rim), turn / 0.5)
                self.drive(0.0, 0.0, 1.0)
            scan = self.fresh_scan()
            with self.lock:
                poses = list(self.poses)
            gt = min(poses, key=lambda p: abs((p.header.stamp - scan.header.stamp).to_sec()))
            self.assertLess(abs((gt.header.stamp - scan.header.stamp).to_sec()), 1e-6,
                            "the scan is stamped with a ground-truth pose")
            t = self.tf_buffer.lookup_transform("base_link", scan.header.frame_id, rospy.Time(0),
                                                rospy.Duration(5.0))
            p = gt.pose.pose
            yaw = yaw_of(p.orientation)
            cx, cy = transform_points([(t.transform.translation.x, t.transform.translation.y)],
                                      (p.position.x, p.position.y, yaw))[0]
            r = np.array(scan.ranges)
            a = scan.angle_min + scan.angle_increment * np.arange(r.size)
            truth = raycast(occupied, world.info, cx, cy, a + yaw, 20.0)
            seen = np.isfinite(r)
            self.assertGreater(seen.sum(), 0.6 * r.size, "too few valid beams")
            # beams where the world is within range are finite, and agree with the ray cast
            inside = truth < scan.range_max - 0.2
            self.assertGreater((seen & inside).sum(), 0.9 * inside.sum())
            err = np.abs(r[seen & inside] - truth[seen & inside])
            rospy.loginfo("scan vs ray cast at yaw %.2f: median %.4f m, 90%% %.4f m, max %.4f m",
                          yaw, np.median(err), np.percentile(err, 90), err.max())
            self.assertLess(np.median(err), 0.03)
            self.assertLess(np.percentile(err, 90), 0.08)
            # beyond range_max the scan says +Inf (use_inf), never a false obstacle
            far = truth > scan.range_max + 0.3
            self.assertTrue(np.all(~np.isfinite(r[far])))


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "sim_test", SimTest)
