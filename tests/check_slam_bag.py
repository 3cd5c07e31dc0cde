#!/usr/bin/python3
"""rostest client: slam_gmapping on a bag recorded from the simulator, against the world's truth.

While the bag plays (`rosbag play --clock` in the .test) it records base_pose_ground_truth; when
the bag has ended (no ground truth for ~idle s of wall time) it looks up map -> base_link at each
ground-truth stamp and checks the position RMSE (~max_rmse, 0.10 m) and worst error
(~max_error), and compares the last map with the world the bag was recorded in (~world, a
map_server yaml; the robot started at its origin, so the SLAM map frame is the world's):
occupied-cell precision and recall within 2 cells, restricted to the walls near cells the map
has observed, >= ~min_precision / ~min_recall (0.9). With ~min_loop_closures > 0 (slam_karto)
the node's last visualization_marker_array must show at least that many loop-closure edges
(the red line list, namespace karto_edges, id 2).
"""
import math
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from nav_msgs.msg import OccupancyGrid, Odometry
from visualization_msgs.msg import MarkerArray

from diffbot_nav_py.conversions import msg_to_occupancy_map
from diffbot_nav_py.evaluation import map_precision_recall, rmse
from diffbot_nav_py.mapio import load_map
from diffbot_base.conversions import quaternion_to_yaw as yaw_of
from diffbot_base.ros.tf import TF_ERRORS


class SlamBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_slam_bag")
        cls.truth, cls.maps, cls.graphs = [], [], []
        cls.last_truth_wall = None
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(300.0))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        rospy.Subscriber("base_pose_ground_truth", Odometry, cls.on_truth, queue_size=100)
        rospy.Subscriber("map", OccupancyGrid, cls.maps.append, queue_size=2)
        rospy.Subscriber("visualization_marker_array", MarkerArray, cls.graphs.append, queue_size=2)
        timeout, idle = rospy.get_param("~timeout", 80.0), rospy.get_param("~idle", 4.0)
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            if cls.last_truth_wall is not None and time.time() - cls.last_truth_wall > idle:
                break
            time.sleep(0.1)

    @classmethod
    def on_truth(cls, msg):
        p = msg.pose.pose
        cls.truth.append((msg.header.stamp, p.position.x, p.position.y, yaw_of(p.orientation)))
        cls.last_truth_wall = time.time()

    def test_trajectory_follows_ground_truth(self):
        self.assertGreater(len(self.truth), 100, "the bag did not play")
        errors, failures = [], 0
        for stamp, x, y, yaw in self.truth[5:]:
            try:
                t = self.tf_buffer.lookup_transform("map", "base_link", stamp)
            except TF_ERRORS:
                failures += 1
                continue
            errors.append(math.hypot(t.transform.translation.x - x, t.transform.translation.y - y))
        rospy.loginfo("check_slam_bag: %d poses compared, %d without tf; RMSE %.3f m, max %.3f m",
                      len(errors), failures, rmse(np.array(errors)), max(errors, default=float("nan")))
        self.assertGreater(len(errors), 0.8 * len(self.truth))
        self.assertLessEqual(rmse(np.array(errors)), rospy.get_param("~max_rmse", 0.10))
        self.assertLessEqual(max(errors), rospy.get_param("~max_error", 0.3))

    def test_map_matches_the_world(self):
        self.assertTrue(self.maps, "no map published")
        grid = msg_to_occupancy_map(self.maps[-1])
        world = load_map(rospy.get_param("~world"))
        score = map_precision_recall(grid.data == 100, grid.info, world.occupied, world.info, 2.0,
                                     observed=grid.data >= 0)
        rospy.loginfo("check_slam_bag: map %s", score)
        self.assertGreaterEqual(score.precision, rospy.get_param("~min_precision", 0.9))
        self.assertGreaterEqual(score.recall, rospy.get_param("~min_recall", 0.9))
        self.assertGreater(score.truth_cells, 1000)

    def test_loops_closed(self):
        wanted = rospy.get_param("~min_loop_closures", 0)
        if wanted <= 0:
            return
        self.assertTrue(self.graphs, "no pose graph published")
        loops = sum(len(m.points) // 2 for m in self.graphs[-1].markers if m.ns == "karto_edges" and m.id == 2)
        rospy.loginfo("check_slam_bag: %d loop-closure edges in the last graph", loops)
        self.assertGreaterEqual(loops, wanted)


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "check_slam_bag", SlamBagTest)
