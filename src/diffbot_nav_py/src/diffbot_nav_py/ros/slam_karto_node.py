"""``slam_karto``: drop-in for ROS 1's slam_karto node (open_karto graph SLAM).

Subscribes ``scan`` (sensor_msgs/LaserScan) and tf (odom_frame → base_frame at each scan stamp,
base_frame → the scan's frame); publishes latched ``map`` (nav_msgs/OccupancyGrid) and
``map_metadata`` every ``map_update_interval`` s after a new graph node, the pose graph as
``visualization_marker_array`` (visualization_msgs/MarkerArray: nodes as a sphere list,
sequential edges blue, loop closures red), serves ``dynamic_map`` (nav_msgs/GetMap) and
broadcasts tf ``map_frame → odom_frame`` every ``transform_publish_period``. Private
parameters are slam_karto's (see :class:`diffbot_nav_py.slam.karto.config.KartoConfig`).

The set-up (parameters, map / map_metadata / tf outputs, dynamic_map, the tf timer), the restart
after a time jump, and the tf and laser handling (rotated / upside-down lasers, late transforms,
beam layout changes) are slam_gmapping's adapter's (:class:`.slam_gmapping_node.SlamGmappingNode`),
reused with this node's name, config class, mapper and marker output.
"""
from __future__ import annotations

import threading

import rospy
from geometry_msgs.msg import Point
from sensor_msgs.msg import LaserScan
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..slam.karto import KartoConfig, KartoSlam
from .slam_gmapping_node import SlamGmappingNode

NODE = "slam_karto"


class SlamKartoNode(SlamGmappingNode):
    name = NODE
    config_class = KartoConfig
    slam_class = KartoSlam

    def _advertise(self) -> None:
        self.marker_pub = rospy.Publisher("visualization_marker_array", MarkerArray, queue_size=1, latch=True)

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


def main() -> None:
    rospy.init_node(NODE)
    SlamKartoNode()
    rospy.spin()
