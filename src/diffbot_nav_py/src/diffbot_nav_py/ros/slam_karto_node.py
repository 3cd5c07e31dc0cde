"""``slam_karto``: drop-in for ROS 1's slam_karto node (open_karto graph SLAM).

Subscribes ``scan`` (sensor_msgs/LaserScan) and tf (odom_frame → base_frame at each scan stamp,
base_frame → the scan's frame); publishes latched ``map`` (nav_msgs/OccupancyGrid) and
``map_metadata`` every ``map_update_interval`` s after a new graph node, the pose graph as
``visualization_marker_array`` (visualization_msgs/MarkerArray: nodes as a sphere list,
sequential edges blue, loop closures red), serves ``dynamic_map`` (nav_msgs/GetMap) and
broadcasts tf ``map_frame → odom_frame`` every ``transform_publish_period``. Private
parameters are slam_karto's (see :class:`diffbot_nav_py.slam.karto.config.KartoConfig`).

The tf and laser handling (rotated / upside-down lasers, late transforms, beam layout changes)
is slam_gmapping's adapter's (:class:`.slam_gmapping_node.SlamGmappingNode`), reused.
"""
from __future__ import annotations

import threading
from typing import Dict, Optional, Tuple

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point, TransformStamped
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap
from sensor_msgs.msg import LaserScan
from std_msgs.msg import ColorRGBA
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from diffbot_base.ros import load_config
from diffbot_base.ros.tf import OthersTransformListener

from ..slam.karto import KartoConfig, KartoSlam
from ..slam.scan import LaserGeometry
from .slam_gmapping_node import (NumpyGetMapResponse, NumpyLaserScan, NumpyOccupancyGrid,
                                 SlamGmappingNode)

NODE = "slam_karto"


class SlamKartoNode(SlamGmappingNode):
    name = NODE

    def __init__(self) -> None:       # not the parent's: another config and mapper
        self.config: KartoConfig = load_config(KartoConfig, NODE)
        self.lock = threading.Lock()
        self.slam = KartoSlam(self.config)
        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        # as slam_gmapping's adapter, whose publish_transform and publish_map this node uses
        self.tf_listener = OthersTransformListener(self.tf_buffer)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
        t = TransformStamped()
        t.header.frame_id = self.config.map_frame
        t.child_frame_id = self.config.odom_frame
        self.tf_msg = TFMessage([t])
        self.map_pub = rospy.Publisher("map", NumpyOccupancyGrid, queue_size=1, latch=True)
        self.meta_pub = rospy.Publisher("map_metadata", MapMetaData, queue_size=1, latch=True)
        self.marker_pub = rospy.Publisher("visualization_marker_array", MarkerArray, queue_size=1, latch=True)
        self.map_msg: Optional[OccupancyGrid] = None
        self.map_to_odom = np.zeros(3)
        self.geometries: Dict[Tuple, LaserGeometry] = {}
        self.laser_poses: Dict[str, Tuple] = {}
        self.scan_count = 0
        self.last_stamp: Optional[rospy.Time] = None
        self.last_map_stamp: Optional[rospy.Time] = None
        self.map_thread: Optional[threading.Thread] = None
        self.last_tf_stamp: Optional[rospy.Time] = None
        rospy.Service("dynamic_map", GetMap, self.on_dynamic_map)
        rospy.Subscriber("scan", NumpyLaserScan, self.on_scan, queue_size=5)
        if self.config.transform_publish_period > 0:
            self.tf_timer = rospy.Timer(rospy.Duration(self.config.transform_publish_period),
                                        self.publish_transform, reset=True)

    def _reset(self) -> None:
        self.slam = KartoSlam(self.config)
        self.tf_buffer.clear()
        self.laser_poses.clear()
        self.geometries.clear()
        self.last_stamp = self.last_map_stamp = None
        self.map_to_odom = np.zeros(3)

    def on_scan(self, msg: LaserScan) -> None:
        inputs = self.scan_input(msg)       # slam_gmapping's adapter: checks, time jumps, tf
        if inputs is None:
            return
        scan, odom, stamp = inputs
        with self.lock:
            try:
                added = self.slam.process(scan, odom, float(msg.range_min), float(msg.range_max))
            except ValueError as err:
                rospy.logwarn_throttle(5.0, "%s: scan not used: %s", self.name, err)
                return
            self.last_stamp = stamp
            if not added:
                return
            self.map_to_odom = self.slam.map_to_odom()
            publish_map = (self.last_map_stamp is None
                           or (stamp - self.last_map_stamp).to_sec() > self.config.map_update_interval)
            occupancy_map = self.slam.occupancy_map() if publish_map else None
            markers = self.graph_markers(msg.header.stamp) if publish_map else None
            if publish_map:
                self.last_map_stamp = stamp
        if markers is not None:
            self.marker_pub.publish(markers)
        if occupancy_map is not None and (self.map_thread is None or not self.map_thread.is_alive()):
            self.map_thread = threading.Thread(target=self.publish_map, args=(occupancy_map,), daemon=True)
            self.map_thread.start()

    def graph_markers(self, stamp) -> MarkerArray:
        """The graph: nodes (sphere list), sequential edges (blue), loop closures (red)."""
        poses = self.slam.graph.poses
        frame = self.config.map_frame
        nodes = Marker(type=Marker.SPHERE_LIST, action=Marker.ADD, ns="karto_nodes", id=0)
        nodes.points = [Point(float(x), float(y), 0.0) for x, y, _ in poses]
        nodes.scale.x = nodes.scale.y = nodes.scale.z = 0.05
        nodes.color = ColorRGBA(0.0, 0.6, 0.0, 1.0)
        out = [nodes]
        for ident, loop, colour in ((1, False, ColorRGBA(0.2, 0.2, 1.0, 0.8)), (2, True, ColorRGBA(1.0, 0.0, 0.0, 1.0))):
            m = Marker(type=Marker.LINE_LIST, action=Marker.ADD, ns="karto_edges", id=ident)
            for e in self.slam.graph.edges:
                if e.loop == loop and e.active:
                    m.points += [Point(float(poses[e.i, 0]), float(poses[e.i, 1]), 0.0),
                                 Point(float(poses[e.j, 0]), float(poses[e.j, 1]), 0.0)]
            m.scale.x = 0.02
            m.color = colour
            out.append(m)
        for m in out:
            m.header.frame_id = frame
            m.header.stamp = stamp
            m.pose.orientation.w = 1.0
        return MarkerArray(markers=out)

    def on_dynamic_map(self, _req):
        with self.lock:
            msg = self.map_msg
        if msg is None:
            raise rospy.ServiceException("slam_karto has no map yet")
        return NumpyGetMapResponse(map=msg)


def main() -> None:
    rospy.init_node(NODE)
    SlamKartoNode()
    rospy.spin()
