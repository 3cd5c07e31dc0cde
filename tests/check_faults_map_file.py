#!/usr/bin/python3
"""Fault suite: map_server started on a yaml without 'origin' survives and recovers."""
import unittest

import rosnode
import rospy
import rostest
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap, LoadMap, LoadMapResponse
from rosgraph_msgs.msg import Log


class MapFileFault(unittest.TestCase):
    def test_broken_map_then_good_map(self):
        rospy.init_node("faults_map_file_test")
        logs = []
        log_sub = rospy.Subscriber("/rosout", Log, lambda m: logs.append(m), queue_size=100)
        maps = []
        rospy.Subscriber("map", OccupancyGrid, lambda m: maps.append(m))
        rospy.wait_for_service("static_map", 30.0)
        deadline = rospy.Time.now() + rospy.Duration(10.0)
        while rospy.Time.now() < deadline and log_sub.get_num_connections() == 0:
            rospy.sleep(0.1)
        rospy.sleep(0.5)
        # the node is alive and says why it has no map
        self.assertTrue(rosnode.rosnode_ping("/map_server", max_count=1))
        with self.assertRaises(rospy.ServiceException) as ctx:
            rospy.ServiceProxy("static_map", GetMap)()
        self.assertIn("no map loaded", str(ctx.exception))
        self.assertIn("'origin'", str(ctx.exception))          # the field at fault is named
        deadline = rospy.Time.now() + rospy.Duration(10.0)
        while rospy.Time.now() < deadline and not any("'origin'" in m.msg for m in logs):
            rospy.sleep(0.1)
        self.assertTrue(any(m.level == Log.ERROR and "'origin'" in m.msg for m in logs),
                        "no error log line naming the missing field")
        self.assertEqual(maps, [])
        # a good map loads later and is published
        resp = rospy.ServiceProxy("change_map", LoadMap)(rospy.get_param("~good_map"))
        self.assertEqual(resp.result, LoadMapResponse.RESULT_SUCCESS)
        deadline = rospy.Time.now() + rospy.Duration(10.0)
        while rospy.Time.now() < deadline and not maps:
            rospy.sleep(0.1)
        self.assertEqual(maps[-1].info.width, 10)
        self.assertEqual(rospy.ServiceProxy("static_map", GetMap)().map.info.width, 10)


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_map_file_test", MapFileFault)
