#!/usr/bin/python3
"""rostest client for slam_gmapping on a replayed bag (after upstream's gmapping-rtest).

Waits (wall time) for a map on the latched ``map`` topic, then checks ``map_metadata``,
``dynamic_map``, ``~entropy``, the map's size and resolution, its share of free cells (the
upstream check), and that tf ``map -> odom`` is broadcast and the node is still alive after the
bag has ended. Private params: ~timeout [s], ~resolution, ~width, ~height (0 = do not check),
~min_free_ratio, ~max_free_ratio, ~settle (s to wait after the first map, then check the last),
~node (name of the slam node), ~entropy (check ``~entropy``:
slam_gmapping's; default true), ~graph (check ``visualization_marker_array`` holds the pose graph's
nodes: slam_karto's; default false).
"""
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
import tf2_ros
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap
from std_msgs.msg import Float64
from visualization_msgs.msg import MarkerArray


class SlamReplayTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("slam_rostest")
        cls.timeout = rospy.get_param("~timeout", 30.0)
        cls.node = rospy.get_param("~node", "/slam_gmapping")
        cls.maps, cls.metas, cls.entropies, cls.graphs = [], [], [], []
        rospy.Subscriber("map", OccupancyGrid, cls.maps.append)
        rospy.Subscriber("map_metadata", MapMetaData, cls.metas.append)
        rospy.Subscriber(cls.node + "/entropy", Float64, cls.entropies.append)
        rospy.Subscriber("visualization_marker_array", MarkerArray, cls.graphs.append)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)

    def wait_for(self, what, seconds):
        deadline = time.time() + seconds
        while not what() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)
        return what()

    def test_map_is_published_and_served(self):
        self.assertTrue(self.wait_for(lambda: self.maps, self.timeout), "no map published")
        time.sleep(rospy.get_param("~settle", 0.0))   # later maps (slam_karto's first is of one scan)
        msg = self.maps[-1]
        self.assertEqual(msg.header.frame_id, "map")
        res = rospy.get_param("~resolution", 0.05)
        self.assertAlmostEqual(msg.info.resolution, res, places=6)
        for name, value in (("width", msg.info.width), ("height", msg.info.height)):
            expected = rospy.get_param("~" + name, 0)
            if expected:
                self.assertEqual(value, expected, name)
        data = np.asarray(msg.data, dtype=np.int8)
        self.assertEqual(data.size, msg.info.width * msg.info.height)
        free = float(np.mean(data == 0))
        self.assertGreaterEqual(free, rospy.get_param("~min_free_ratio", 0.0001))
        self.assertLessEqual(free, rospy.get_param("~max_free_ratio", 0.01))
        self.assertGreater(int(np.sum(data == 100)), 10, "no walls in the map")
        self.assertTrue(self.wait_for(lambda: self.metas, 5.0), "no map_metadata")
        self.assertEqual((self.metas[-1].width, self.metas[-1].height), (msg.info.width, msg.info.height))
        rospy.wait_for_service("dynamic_map", 5.0)
        served = rospy.ServiceProxy("dynamic_map", GetMap)().map
        self.assertEqual((served.info.width, served.info.height), (msg.info.width, msg.info.height))
        if rospy.get_param("~entropy", True):
            self.assertTrue(self.wait_for(lambda: self.entropies, 5.0), "no entropy published")
            self.assertGreater(self.entropies[-1].data, 0.0)
        if rospy.get_param("~graph", False):
            self.assertTrue(self.wait_for(lambda: self.graphs, 5.0), "no visualization_marker_array")
            nodes = [m for m in self.graphs[-1].markers if m.ns == "karto_nodes"]
            self.assertTrue(nodes and len(nodes[0].points) >= 1, "no graph nodes in the markers")
            self.assertEqual(nodes[0].header.frame_id, msg.header.frame_id)

    def test_map_to_odom_is_broadcast_and_node_survives(self):
        ok = self.wait_for(lambda: self.tf_buffer.can_transform("map", "odom", rospy.Time(0)), self.timeout)
        self.assertTrue(ok, "no map -> odom transform")
        t = self.tf_buffer.lookup_transform("map", "odom", rospy.Time(0))
        values = [t.transform.translation.x, t.transform.translation.y, t.transform.rotation.w]
        self.assertTrue(np.all(np.isfinite(values)))
        # the node must still be there once the whole bag has been played
        self.wait_for(lambda: self.maps, self.timeout)
        time.sleep(rospy.get_param("~survive", 3.0))
        self.assertTrue(rosnode.rosnode_ping(self.node, max_count=1), "slam node died")


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "slam_rostest", SlamReplayTest)
