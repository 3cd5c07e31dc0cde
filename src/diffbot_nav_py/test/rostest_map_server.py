#!/usr/bin/python3
"""rostest client for map_server / map_saver (the upstream rtest cases plus change_map and saving)."""
import math
import os
import unittest

import numpy as np
import rospy
import rostest
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap, LoadMap, LoadMapResponse
from PIL import Image


def expected_grid():
    """testmap.pgm's pattern (see maps/make_test_maps.py) as trinary grid rows bottom-up."""
    r, c = np.mgrid[0:10, 0:10]
    grid = np.zeros((10, 10), dtype=np.int8)
    grid[5, :] = -1
    grid[(r + 2 * c) % 7 == 0] = 100
    return grid[::-1]


class MapServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("map_server_test")
        cls.maps = rospy.get_param("~maps")
        cls.msgs, cls.metas = [], []
        rospy.Subscriber("map", OccupancyGrid, lambda m: cls.msgs.append(m))
        rospy.Subscriber("map_metadata", MapMetaData, lambda m: cls.metas.append(m))

    def check_map(self, msg, origin=(2.0, 3.0, 1.0)):
        self.assertEqual(msg.header.frame_id, "map")
        self.assertAlmostEqual(msg.info.resolution, 0.1, places=6)
        self.assertEqual((msg.info.width, msg.info.height), (10, 10))
        self.assertAlmostEqual(msg.info.origin.position.x, origin[0])
        self.assertAlmostEqual(msg.info.origin.position.y, origin[1])
        self.assertAlmostEqual(2 * math.atan2(msg.info.origin.orientation.z, msg.info.origin.orientation.w), origin[2])
        np.testing.assert_array_equal(np.array(msg.data, dtype=np.int8).reshape(10, 10), expected_grid())

    def wait(self, items, n=1, timeout=30.0):
        deadline = rospy.Time.now() + rospy.Duration(timeout)
        while len(items) < n and rospy.Time.now() < deadline:
            rospy.sleep(0.05)
        self.assertGreaterEqual(len(items), n, "waited %.0f s for %d message(s)" % (timeout, n))

    def test_1_static_map_service(self):
        rospy.wait_for_service("static_map", 30.0)
        self.check_map(rospy.ServiceProxy("static_map", GetMap)().map)

    def test_2_latched_topics(self):
        self.wait(self.msgs)
        self.check_map(self.msgs[0])
        self.wait(self.metas)
        self.assertEqual((self.metas[0].width, self.metas[0].height), (10, 10))

    def test_3_map_saver_output(self):
        saved = rospy.get_param("~saved")
        deadline = rospy.Time.now() + rospy.Duration(30.0)
        while not os.path.exists(saved + ".yaml") and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        rospy.sleep(0.5)
        pixels = np.asarray(Image.open(saved + ".pgm"))
        original = np.asarray(Image.open(os.path.join(self.maps, "testmap.pgm")))
        np.testing.assert_array_equal(pixels, original)
        text = open(saved + ".yaml").read()
        self.assertIn("image: diffbot_map_saver_test.pgm", text)
        self.assertIn("origin: [2.0, 3.0, 1.0]", text)

    def test_4_change_map(self):
        rospy.wait_for_service("change_map", 30.0)
        change = rospy.ServiceProxy("change_map", LoadMap)
        # a yaml without 'origin' is refused; the current map stays
        self.assertEqual(change(os.path.join(self.maps, "broken.yaml")).result,
                         LoadMapResponse.RESULT_UNDEFINED_FAILURE)
        self.check_map(rospy.ServiceProxy("static_map", GetMap)().map)
        n = len(self.msgs)
        resp = change(os.path.join(self.maps, "testmap_negate.yaml"))
        self.assertEqual(resp.result, LoadMapResponse.RESULT_SUCCESS)
        self.wait(self.msgs, n + 1)
        data = np.array(self.msgs[-1].data, dtype=np.int8).reshape(10, 10)
        # negated: the black cells are now free, white ones occupied, grey (p 0.8 after negation) occupied
        expected = expected_grid()
        np.testing.assert_array_equal(data[expected == 100], 0)
        np.testing.assert_array_equal(data[expected == 0], 100)
        self.assertAlmostEqual(self.msgs[-1].info.origin.position.x, -2.0)


if __name__ == "__main__":
    rostest.rosrun("diffbot_nav_py", "map_server_test", MapServerTest)
