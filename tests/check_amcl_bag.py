#!/usr/bin/python3
"""rostest client for amcl: replays a bag recorded from the simulator (tests/record_bags.py) and
compares map -> base_link with the bag's ground truth.

In the style of upstream amcl's basic_localization.py, but checked at every ground-truth stamp
(20 Hz) inside the check windows (not at one instant) against /base_pose_ground_truth.

Private params: ~bag (path), ~rate (playback rate, 3.0), ~global_localization (false: call it
before playing), ~windows (list of [from, to] or [from, to, tol_d, tol_a] in s of bag time
since its start; default [[~check_after, end]]), ~tol_d [m], ~tol_a [rad] (the default
tolerances), ~still_after [s of bag time: the robot stands
still from then on; no amcl_pose may be stamped later than that + 0.5 s]. The node publishes
/clock (bag start − 1 s) until amcl has its map (map_server waits for a clock), then starts
`rosbag play --clock`.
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

def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class AmclBagTest(unittest.TestCase):
    def setUp(self):
        rospy.init_node("check_amcl_bag", anonymous=True)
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
        self.windows = [(float(w[0]), float(w[1]), float(w[2]) if len(w) > 2 else self.tol_d,
                         float(w[3]) if len(w) > 3 else self.tol_a) for w in rospy.get_param(
            "~windows", [[self.check_after, self.bag_end - self.bag_start]])]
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
        for start, end, tol_d, tol_a in self.windows:
            self.check_window(truth, start, end, tol_d, tol_a)
        last = poses[-1]
        self.assertLess(last.pose.covariance[0], 0.1, "the final cloud is still spread out")
        if self.still_after is not None:
            late = [p.header.stamp.to_sec() - self.bag_start for p in poses
                    if p.header.stamp.to_sec() > self.bag_start + float(self.still_after) + 0.5]
            self.assertEqual(late, [], "amcl_pose published while the robot stood still")
            # ...but map -> odom keeps coming, post-dated: it is known past the last scan
            self.tf_buffer.lookup_transform("map", "odom", rospy.Time.from_sec(self.bag_end + 0.05))


    def check_window(self, truth, start, end, tol_d, tol_a):
        """map -> base_link against the truth at every ground-truth stamp in [start, end]."""
        errors, misses = [], 0
        for stamp, x, y, yaw in truth:
            if not start <= stamp.to_sec() - self.bag_start <= end:
                continue
            try:
                t = self.tf_buffer.lookup_transform("map", "base_link", stamp).transform
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
                misses += 1
                continue
            d = math.hypot(t.translation.x - x, t.translation.y - y)
            a = abs(math.remainder(yaw_of(t.rotation) - yaw, 2 * math.pi))
            errors.append((stamp.to_sec() - self.bag_start, d, a))
        self.assertTrue(errors, f"no map -> base_link in [{start}, {end}] s")
        every = max(1, len(errors) // 20)
        print("[check_amcl_bag] t [s], position [m], yaw [rad] error: " + ", ".join(
            f"{t:.0f} {d:.2f} {a:.2f}" for t, d, a in errors[::every]))
        self.assertGreater(len(errors), 0.9 * (len(errors) + misses),
                           f"map -> base_link missing at {misses} of {len(errors) + misses} check times")
        worst_d = max(errors, key=lambda e: e[1])
        worst_a = max(errors, key=lambda e: e[2])
        mean_d = sum(e[1] for e in errors) / len(errors)
        rospy.loginfo("check_amcl_bag %s [%.0f, %.0f] s: %d checks; position error max %.3f m (t=%.1f s), "
                      "mean %.3f m; yaw error max %.3f rad (t=%.1f s)", self.bag, start, end, len(errors),
                      worst_d[1], worst_d[0], mean_d, worst_a[2], worst_a[0])
        print(f"[check_amcl_bag] [{start:.0f}, {end:.0f}] s: position error max {worst_d[1]:.3f} m "
              f"mean {mean_d:.3f} m, yaw error max {worst_a[2]:.3f} rad over {len(errors)} checks")
        self.assertLessEqual(worst_d[1], tol_d, f"position error {worst_d[1]:.3f} m at t={worst_d[0]:.1f} s")
        self.assertLessEqual(worst_a[2], tol_a, f"yaw error {worst_a[2]:.3f} rad at t={worst_a[0]:.1f} s")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "check_amcl_bag", AmclBagTest)
