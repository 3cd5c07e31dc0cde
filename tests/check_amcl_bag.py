#!/usr/bin/python3
"""rostest client for amcl: replays a bag recorded from the simulator (tests/record_bags.py),
paced on amcl, and compares map -> base_link with the bag's ground truth.

In the style of upstream amcl's basic_localization.py, but checked at every ground-truth stamp
inside the check windows (not at one instant), and replayed by this node itself instead of
`rosbag play`: the bag's /tf_static (latched), /tf, /odom, /base_pose_ground_truth and /scan go
out in bag order with /clock at each message's time, and after every scan the replay waits
until amcl has sent its map -> odom for that scan (stamped scan stamp + ~transform_tolerance, as
amcl does for every scan it processes) before it goes on. amcl thus sees every scan of the
drive, whatever the load of the machine, and the result does not depend on CPU speed (amcl
itself is unchanged: upstream's scan queue of 1, its tf lookups, its update rules). While
waiting, /clock creeps forward (never backwards, and before the next message's time unless amcl
has not answered for a wall second, then up to 50 ms past it), so a tf lookup amcl makes with a
timeout can finish: tf2's wait polls with a sleep in sim time, which a clock held still would
never end.

Private params: ~bag (path), ~global_localization (false: call the service before the first
message), ~windows (list of [from, to] or [from, to, tol_d, tol_a] in s of bag time since its
start; default [[~check_after, end]]), ~tol_d [m], ~tol_a [rad] (the default tolerances),
~scan_timeout [wall s] (how long to wait for amcl's answer to one scan, 30), ~max_cov_xx [m^2]
(the last amcl_pose's x variance must be below it, 0.1), ~spread ([from, to, cov_xx]: some
amcl_pose stamped in [from, to] s of bag time must have an x variance >= cov_xx [m^2], e.g. the
cloud spreading after a kidnapping; default: not checked). Before the bag starts the node
publishes /clock (bag start − 1 s) until amcl has its map (map_server waits for a clock).
"""
import io
import math
import threading
import time
import unittest

import rosbag
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage
from diffbot_base.conversions import quaternion_to_yaw as yaw_of
from diffbot_base.geometry import strip_frame, wrap_angle
from diffbot_base.ros.tf import TF_ERRORS, lookup_pose2d


def as_transform_stamped(t):
    """A bag's TransformStamped (rosbag's own generated class) as geometry_msgs' class for tf2."""
    buff = io.BytesIO()
    t.serialize(buff)
    return TransformStamped().deserialize(buff.getvalue())


class AmclBagTest(unittest.TestCase):
    STUCK_AFTER = 1.0     # [wall s] without amcl's answer before the clock may pass the next message
    STUCK_CREEP = 0.05    # [s] how far past the next message's time it may then creep

    def setUp(self):
        rospy.init_node("check_amcl_bag", anonymous=True)
        self.bag = rospy.get_param("~bag")
        self.global_loc = bool(rospy.get_param("~global_localization", False))
        self.check_after = float(rospy.get_param("~check_after", 10.0))
        self.tol_d = float(rospy.get_param("~tol_d", 0.15))
        self.tol_a = float(rospy.get_param("~tol_a", 0.1))
        self.scan_timeout = float(rospy.get_param("~scan_timeout", 30.0))
        self.max_cov_xx = float(rospy.get_param("~max_cov_xx", 0.1))
        self.spread = rospy.get_param("~spread", None)
        self.transform_tolerance = float(rospy.get_param("amcl/transform_tolerance", 0.1))
        with rosbag.Bag(self.bag) as bag:
            self.bag_start = bag.get_start_time()
            self.bag_end = bag.get_end_time()
            self.messages = list(bag.read_messages(topics=[
                "/tf", "/tf_static", "/odom", "/scan", "/base_pose_ground_truth"]))
        self.windows = [(float(w[0]), float(w[1]), float(w[2]) if len(w) > 2 else self.tol_d,
                         float(w[3]) if len(w) > 3 else self.tol_a) for w in rospy.get_param(
            "~windows", [[self.check_after, self.bag_end - self.bag_start]])]
        self.clock_t0 = time.time()
        self.clock_now = None               # the latest /clock sent [s]
        self.clock_passed = 0               # scans whose answer needed the clock past the next message
        self.cond = threading.Condition()
        self.poses, self.clouds = [], []
        self.map_odom_stamp = None          # latest map -> odom stamp from amcl [s]
        # map -> base_link is looked up in this buffer: the bag's odom -> base_link and amcl's
        # map -> odom as it sent them
        self.buffer = tf2_ros.Buffer(rospy.Duration(1000.0))
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.pubs = {
            "/tf": rospy.Publisher("/tf", TFMessage, queue_size=100),
            "/tf_static": rospy.Publisher("/tf_static", TFMessage, queue_size=10, latch=True),
            "/odom": rospy.Publisher("/odom", Odometry, queue_size=100),
            "/base_pose_ground_truth": rospy.Publisher("/base_pose_ground_truth", Odometry, queue_size=100),
            "/scan": rospy.Publisher("/scan", LaserScan, queue_size=10),
        }
        rospy.Subscriber("/tf", TFMessage, self.on_tf, queue_size=1000)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self.on_pose, queue_size=100)
        rospy.Subscriber("particlecloud", PoseArray, self.on_cloud, queue_size=10)

    # ------------------------------------------------------------------ callbacks
    def on_tf(self, msg):
        for t in msg.transforms:
            if strip_frame(t.header.frame_id) == "map" and strip_frame(t.child_frame_id) == "odom":
                self.buffer.set_transform(t, "amcl")
                with self.cond:
                    stamp = t.header.stamp.to_sec()
                    if self.map_odom_stamp is None or stamp > self.map_odom_stamp:
                        self.map_odom_stamp = stamp
                    self.cond.notify_all()

    def on_pose(self, msg):
        with self.cond:
            self.poses.append(msg)

    def on_cloud(self, msg):
        with self.cond:
            self.clouds.append(len(msg.poses))
            self.cond.notify_all()

    # ------------------------------------------------------------------ replay
    def publish_clock(self, t):
        """/clock at t, never backwards (a tf listener clears its buffer on a jump back)."""
        self.clock_now = t if self.clock_now is None else max(self.clock_now, t)
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.clock_now)))

    def hold_clock_until(self, condition, timeout):
        """Publish a constant /clock before the bag starts until condition() or timeout [wall s]."""
        deadline = time.time() + timeout
        while time.time() < deadline and not condition():
            # creeping forward (rospy.sleep in other nodes needs the clock to advance), staying
            # before the bag's first message
            self.publish_clock(self.bag_start - 1.0 + min(0.9, 0.01 * (time.time() - self.clock_t0)))
            time.sleep(0.05)
        return condition()

    def wait_for_amcl(self, scan_stamp, now, next_time):
        """Wait until amcl's map -> odom for the scan stamped scan_stamp has arrived; True if so."""
        wanted = scan_stamp + self.transform_tolerance - 1e-3
        started = time.time()
        deadline = started + self.scan_timeout
        creep, passed = now, False
        while not rospy.is_shutdown():
            with self.cond:
                if self.map_odom_stamp is not None and self.map_odom_stamp >= wanted:
                    return True
                if time.time() > deadline:
                    return False
                self.cond.wait(0.05)
            # the clock creeps forward by 1 ms per 50 ms of waiting, staying before the next message;
            # after STUCK_AFTER s it may pass the next message by up to STUCK_CREEP: amcl may be
            # polling tf for a transform that reached it late (a loaded machine), and that poll
            # sleeps in sim time, so a clock held still would leave it asleep until the timeout
            stuck = time.time() - started > self.STUCK_AFTER
            if creep + 1e-3 < next_time - 1e-3 or (stuck and creep < max(now, next_time) + self.STUCK_CREEP):
                if creep + 1e-3 >= next_time - 1e-3 and not passed:
                    passed = True
                    self.clock_passed += 1
                creep += 1e-3
                self.publish_clock(creep)
        return False

    def wait_for_subscribers(self, timeout):
        deadline = time.time() + timeout
        needed = ("/tf", "/scan", "/tf_static")
        while time.time() < deadline:
            if all(self.pubs[name].get_num_connections() > 0 for name in needed):
                return True
            time.sleep(0.05)
        return False

    def replay(self):
        """Every message in bag order, each scan paced on amcl; returns (scans, unanswered)."""
        scans, unanswered, last_odom_stamp, pending = 0, [], -math.inf, []
        times = [t.to_sec() for _, _, t in self.messages] + [math.inf]
        for i, (topic, msg, t) in enumerate(self.messages):
            now = t.to_sec()
            self.publish_clock(now)
            if topic == "/scan":
                pending.append(msg)
            else:
                self.pubs[topic].publish(msg)
                if topic == "/tf":
                    for tr in msg.transforms:
                        if strip_frame(tr.child_frame_id) == "base_link":
                            self.buffer.set_transform(as_transform_stamped(tr), "bag")
                            last_odom_stamp = max(last_odom_stamp, tr.header.stamp.to_sec())
            # a scan goes out once the odometry at its stamp is out (amcl looks it up)
            while pending and (pending[0].header.stamp.to_sec() <= last_odom_stamp + 1e-6
                               or i == len(self.messages) - 1):
                scan = pending.pop(0)
                self.pubs["/scan"].publish(scan)
                scans += 1
                if not self.wait_for_amcl(scan.header.stamp.to_sec(), now, times[i + 1]):
                    unanswered.append(scan.header.stamp.to_sec() - self.bag_start)
        return scans, unanswered

    # ------------------------------------------------------------------ the test
    def test_localisation_along_the_drive(self):
        self.assertTrue(self.hold_clock_until(lambda: bool(self.clouds), 60.0),
                        "amcl never published its particle cloud (no map?)")
        if self.global_loc:
            rospy.wait_for_service("global_localization", 10.0)
            n = len(self.clouds)
            rospy.ServiceProxy("global_localization", Empty)()
            self.assertTrue(self.hold_clock_until(lambda: len(self.clouds) > n, 10.0))
            with self.cond:
                self.assertEqual(self.clouds[-1], rospy.get_param("amcl/max_particles"),
                                 "global_localization: max_particles uniform poses")
        self.assertTrue(self.wait_for_subscribers(20.0), "amcl does not subscribe to /scan and /tf")
        started = time.time()
        scans, unanswered = self.replay()
        rospy.loginfo("check_amcl_bag: %d scans replayed in %.1f s wall (%d answered only once the clock "
                      "passed the next message)", scans, time.time() - started, self.clock_passed)
        self.assertGreater(scans, 100, "the bag has too few scans")
        self.assertEqual(unanswered, [], f"amcl sent no map -> odom within {self.scan_timeout} s "
                                         f"for the scans at these bag times [s]")
        truth = [(msg.header.stamp, msg.pose.pose) for topic, msg, _ in self.messages
                 if topic == "/base_pose_ground_truth"]
        self.assertGreater(len(truth), 100, "no ground truth in the bag")
        with self.cond:
            poses = list(self.poses)
        self.assertGreater(len(poses), 5, "amcl_pose not published")
        # every window's figures are printed before the first failure is reported
        failures = [f for window in self.windows for f in self.check_window(truth, *window)]
        self.assertEqual(failures, [], "; ".join(failures))
        self.assertLess(poses[-1].pose.covariance[0], self.max_cov_xx, "the final cloud is still spread out")
        if self.spread is not None:
            start, end, cov_xx = (float(v) for v in self.spread)
            spreads = [p.pose.covariance[0] for p in poses
                       if start <= p.header.stamp.to_sec() - self.bag_start <= end]
            self.assertTrue(spreads, f"no amcl_pose in [{start}, {end}] s")
            print(f"[check_amcl_bag] amcl_pose x variance in [{start:.0f}, {end:.0f}] s: max {max(spreads):.3f} m^2")
            self.assertGreaterEqual(max(spreads), cov_xx, f"the cloud did not spread in [{start}, {end}] s "
                                    f"(x variance at most {max(spreads):.3f} m^2)")

    def check_window(self, truth, start, end, tol_d, tol_a):
        """map -> base_link against the truth at every ground-truth stamp in [start, end];
        returns the failed bounds (messages)."""
        errors, misses = [], 0
        for stamp, p in truth:
            if not start <= stamp.to_sec() - self.bag_start <= end:
                continue
            try:
                x, y, yaw = lookup_pose2d(self.buffer, "map", "base_link", stamp)
            except TF_ERRORS:
                misses += 1
                continue
            d = math.hypot(x - p.position.x, y - p.position.y)
            a = abs(wrap_angle(yaw - yaw_of(p.orientation)))
            errors.append((stamp.to_sec() - self.bag_start, d, a))
        self.assertTrue(errors, f"no map -> base_link in [{start}, {end}] s")
        every = max(1, len(errors) // 20)
        print("[check_amcl_bag] t [s], position [m], yaw [rad] error: " + ", ".join(
            f"{t:.0f} {d:.2f} {a:.2f}" for t, d, a in errors[::every]))
        # the last ground-truth stamps may lie past amcl's last (post-dated) correction
        self.assertGreater(len(errors), 0.95 * (len(errors) + misses),
                           f"map -> base_link missing at {misses} of {len(errors) + misses} check times")
        worst_d = max(errors, key=lambda e: e[1])
        worst_a = max(errors, key=lambda e: e[2])
        mean_d = sum(e[1] for e in errors) / len(errors)
        summary = (f"check_amcl_bag {self.bag} [{start:.0f}, {end:.0f}] s: {len(errors)} checks; position "
                   f"error max {worst_d[1]:.3f} m (t={worst_d[0]:.1f} s), mean {mean_d:.3f} m; yaw error "
                   f"max {worst_a[2]:.3f} rad (t={worst_a[0]:.1f} s)")
        rospy.loginfo(summary)
        print("[" + summary + "]")
        failed = []
        if worst_d[1] > tol_d:
            failed.append(f"[{start}, {end}] s: position error {worst_d[1]:.3f} m > {tol_d} m at t={worst_d[0]:.1f} s")
        if worst_a[2] > tol_a:
            failed.append(f"[{start}, {end}] s: yaw error {worst_a[2]:.3f} rad > {tol_a} rad at t={worst_a[0]:.1f} s")
        return failed


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "check_amcl_bag", AmclBagTest)
