#!/usr/bin/python3
"""rostest client for amcl: replays a bag of a simulated drive, compares map -> base_link with truth.

In the style of upstream amcl's basic_localization.py, but checked along the whole drive after
~check_after seconds (not at one instant) against /base_pose_ground_truth from the bag.

Private params: ~bag (path), ~rate (playback rate, 3.0), ~global_localization (false: call it
before playing), ~check_after [s of bag time], ~tol_d [m], ~tol_a [rad], ~still_after [s of bag
time: the robot stands still from then on; no amcl_pose may be stamped later than that + 0.5 s].
The node publishes /clock (bag start − 1 s) until amcl has its map (map_server waits for a
clock), then starts `rosbag play --clock`.
"""
import math
import subprocess
import threading
import time
import unittest

import rosbag
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Empty

PKG = "diffbot_nav_py"


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class AmclBagTest(unittest.TestCase):
    def setUp(self):
        rospy.init_node("amcl_bag_test", anonymous=True)
        self.bag = rospy.get_param("~bag")
        self.rate = float(rospy.get_param("~rate", 3.0))
        self.global_loc = bool(rospy.get_param("~global_localization", False))
        self.check_after = float(rospy.get_param("~check_after", 10.0))
        self.tol_d = float(rospy.get_param("~tol_d", 0.2))
        self.tol_a = float(rospy.get_param("~tol_a", 0.1))
        self.still_after = rospy.get_param("~still_after", None)
        with rosbag.Bag(self.bag) as bag:
            self.bag_start = bag.get_start_time()
            self.bag_end = bag.get_end_time()
        self.clock_t0 = time.time()
        self.lock = threading.Lock()
        self.truth, self.poses, self.clouds = [], [], []
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(300.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        rospy.Subscriber("base_pose_ground_truth", Odometry, self.on_truth, queue_size=100)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self.on_pose, queue_size=100)
        rospy.Subscriber("particlecloud", PoseArray, self.on_cloud, queue_size=10)

    def on_truth(self, msg):
        p = msg.pose.pose
        with self.lock:
            self.truth.append((msg.header.stamp, p.position.x, p.position.y, yaw_of(p.orientation)))

    def on_pose(self, msg):
        with self.lock:
            self.poses.append(msg)

    def on_cloud(self, msg):
        with self.lock:
            self.clouds.append(len(msg.poses))

    def hold_clock_until(self, condition, timeout):
        """Publish a constant /clock before the bag starts until condition() or timeout [wall s]."""
        pub = rospy.Publisher("/clock", Clock, queue_size=1)
        start = time.time()
        deadline = start + timeout
        while time.time() < deadline and not condition():
            # creeping forward (rospy.sleep in other nodes needs the clock to advance), staying
            # before the bag's first message
            t = self.bag_start - 1.0 + min(0.9, 0.01 * (time.time() - self.clock_t0))
            pub.publish(Clock(clock=rospy.Time.from_sec(t)))
            time.sleep(0.05)
        pub.unregister()
        return condition()

    def test_localisation_along_the_drive(self):
        self.assertTrue(self.hold_clock_until(lambda: bool(self.clouds), 40.0),
                        "amcl never published its particle cloud (no map?)")
        if self.global_loc:
            rospy.wait_for_service("global_localization", 10.0)
            n = len(self.clouds)
            rospy.ServiceProxy("global_localization", Empty)()
            self.assertTrue(self.hold_clock_until(lambda: len(self.clouds) > n, 10.0))
            with self.lock:
                self.assertEqual(self.clouds[-1], 5000, "global_localization: max_particles uniform poses")
        player = subprocess.Popen(["rosbag", "play", "--clock", "-q", "-r", str(self.rate), self.bag],
                                  stdout=subprocess.DEVNULL)
        try:
            player.wait(timeout=(self.bag_end - self.bag_start) / self.rate + 30.0)
        finally:
            if player.poll() is None:
                player.kill()
        time.sleep(0.5)
        with self.lock:
            truth = list(self.truth)
            poses = list(self.poses)
        self.assertGreater(len(truth), 100, "ground truth not received")
        self.assertGreater(len(poses), 5, "amcl_pose not published")
        errors = []
        misses = 0
        for stamp, x, y, yaw in truth:
            if stamp.to_sec() < self.bag_start + self.check_after:
                continue
            try:
                t = self.tf_buffer.lookup_transform("map", "base_link", stamp).transform
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
                misses += 1
                continue
            d = math.hypot(t.translation.x - x, t.translation.y - y)
            a = abs(math.remainder(yaw_of(t.rotation) - yaw, 2 * math.pi))
            errors.append((stamp.to_sec() - self.bag_start, d, a))
        self.assertGreater(len(errors), 0.9 * (len(errors) + misses),
                           f"map -> base_link missing at {misses} of {len(errors) + misses} check times")
        worst_d = max(errors, key=lambda e: e[1])
        worst_a = max(errors, key=lambda e: e[2])
        mean_d = sum(e[1] for e in errors) / len(errors)
        rospy.loginfo("amcl_bag_test %s: %d checks; position error max %.3f m (t=%.1f s), mean %.3f m; "
                      "yaw error max %.3f rad (t=%.1f s)", self.bag, len(errors), worst_d[1], worst_d[0],
                      mean_d, worst_a[2], worst_a[0])
        print(f"[amcl_bag_test] position error max {worst_d[1]:.3f} m mean {mean_d:.3f} m, "
              f"yaw error max {worst_a[2]:.3f} rad over {len(errors)} checks")
        self.assertLessEqual(worst_d[1], self.tol_d, f"position error {worst_d[1]:.3f} m at t={worst_d[0]:.1f} s")
        self.assertLessEqual(worst_a[2], self.tol_a, f"yaw error {worst_a[2]:.3f} rad at t={worst_a[0]:.1f} s")
        last = poses[-1]
        self.assertLess(last.pose.covariance[0], 0.1, "the final cloud is still spread out")
        if self.still_after is not None:
            late = [p.header.stamp.to_sec() - self.bag_start for p in poses
                    if p.header.stamp.to_sec() > self.bag_start + float(self.still_after) + 0.5]
            self.assertEqual(late, [], "amcl_pose published while the robot stood still")
            # ...but map -> odom keeps coming, post-dated: it is known past the last scan
            self.tf_buffer.lookup_transform("map", "odom", rospy.Time.from_sec(self.bag_end + 0.05))


if __name__ == "__main__":
    rostest.rosrun(PKG, "amcl_bag_test", AmclBagTest)
