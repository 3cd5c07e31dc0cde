"""ROS adapter of a layered costmap (costmap_2d's Costmap2DROS) for use inside move_base.

Namespace ``~<name>/`` (``/move_base/global_costmap``, ``/move_base/local_costmap``): reads the
parameters (flat thesis style or ``plugins:``), subscribes the static layer's map and the obstacle
layers' observation sources (LaserScan, PointCloud, PointCloud2), updates at
``update_frequency`` from tf ``global_frame <- robot_base_frame`` and publishes ``costmap``
(OccupancyGrid, upstream's value translation) and ``footprint`` (PolygonStamped) at
``publish_frequency``. Also subscribes ``footprint`` (geometry_msgs/Polygon), like upstream.
A topic nobody subscribes is not built; the latched ``costmap`` is published at once to a
subscriber that connects (so it gets the current grid, as from the latch).
"""
from __future__ import annotations

import math
import threading
from typing import Optional, Tuple

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point32, Polygon, PolygonStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import LaserScan, PointCloud, PointCloud2

from diffbot_base.geometry import strip_frame
from diffbot_base.ros.tf import TF_ERRORS, transform_to_matrix, transform_to_pose2d

from ..conversions import OccupancyGridArray, grid_info_to_metadata, msg_to_occupancy_map
from ..costmap.costmap2d import to_occupancy_values
from ..costmap.layered import LayeredCostmap, build_costmap

class _OnSubscribe(rospy.SubscribeListener):
    """Calls ``callback`` when a subscriber connects to the topic."""

    def __init__(self, callback) -> None:
        super().__init__()
        self.callback = callback

    def peer_subscribe(self, topic_name, topic_publish, peer_publish) -> None:
        self.callback()


class Costmap2DROS:
    def __init__(self, name: str, tf_buffer: tf2_ros.Buffer) -> None:
        self.name = name
        self.tf = tf_buffer
        ns = "~" + name
        try:
            self.costmap, warnings = build_costmap(rospy.get_param(ns, {}))
        except ValueError as err:
            rospy.logfatal("move_base: %s: %s", name, err)
            raise SystemExit(2)
        for w in warnings:
            rospy.logwarn("move_base: %s: %s", name, w)
        self.config = self.costmap.config
        self.lock = threading.RLock()
        self.stopped = False
        self.robot_pose: Optional[Tuple[float, float, float]] = None
        self.costmap_pub = rospy.Publisher(ns + "/costmap", OccupancyGrid, queue_size=1, latch=True,
                                           subscriber_listener=_OnSubscribe(self.on_costmap_subscriber))
        self.footprint_pub = rospy.Publisher(ns + "/" + self.config.published_footprint_topic,
                                             PolygonStamped, queue_size=1)
        if self.config.footprint_topic != self.config.published_footprint_topic:
            rospy.Subscriber(ns + "/" + self.config.footprint_topic, Polygon, self.on_footprint, queue_size=1)
        else:   # upstream subscribes a Polygon on the name it publishes a PolygonStamped on; rospy cannot
            rospy.logdebug("move_base: %s: footprint_topic equals published_footprint_topic: the footprint "
                           "is not subscribed (set footprint_topic to another name to change it at run time)",
                           name)
        self.subs = []
        for layer in self.costmap.layers_of("static"):
            self.subs.append(rospy.Subscriber(layer.config.map_topic, OccupancyGrid,
                                              self.on_map, callback_args=layer, queue_size=1))
        for layer in self.costmap.layers_of("obstacle"):
            for src in layer.config.sources:
                msg_type = {"LaserScan": LaserScan, "PointCloud": PointCloud,
                            "PointCloud2": PointCloud2}[src.data_type]
                self.subs.append(rospy.Subscriber(src.topic, msg_type, self.on_observation,
                                                  callback_args=(layer, src), queue_size=5))
        rospy.loginfo("move_base: %s: %s; layers %s; footprint %s (inscribed %.3f m, circumscribed %.3f m)",
                      name, self.config, [(l.name, l.kind) for l in self.costmap.layers],
                      self.costmap.footprint.round(3).tolist(), self.costmap.inscribed_radius,
                      self.costmap.circumscribed_radius)
        self.update_timer = None
        if self.config.update_frequency > 0:
            self.update_timer = rospy.Timer(rospy.Duration(1.0 / self.config.update_frequency), self.update, reset=True)
        self.publish_timer = None
        if self.config.publish_frequency > 0:
            self.publish_timer = rospy.Timer(rospy.Duration(1.0 / self.config.publish_frequency), self.publish, reset=True)

    # inputs -------------------------------------------------------------------------------------
    def on_footprint(self, msg: Polygon) -> None:
        fp = np.array([[p.x, p.y] for p in msg.points], dtype=float).reshape(-1, 2)
        if len(fp) and (len(fp) < 3 or not np.isfinite(fp).all()):
            rospy.logwarn_throttle(5.0, "move_base: %s: footprint message needs >= 3 finite points; ignored", self.name)
            return
        with self.lock:
            self.costmap.set_footprint(fp)

    def on_map(self, msg: OccupancyGrid, layer) -> None:
        try:
            occ = msg_to_occupancy_map(msg)
        except ValueError as err:
            rospy.logwarn_throttle(5.0, "move_base: %s: bad map: %s", self.name, err)
            return
        frame = strip_frame(msg.header.frame_id)
        if frame and frame != self.config.global_frame:
            rospy.logwarn_throttle(10.0, "move_base: %s: map frame '%s' is not the global frame '%s'",
                                   self.name, frame, self.config.global_frame)
        with self.lock:
            self.costmap.set_static_map(occ.data, occ.info)
        rospy.loginfo("move_base: %s: received a %d x %d map at %.3f m/cell", self.name,
                      occ.info.width, occ.info.height, occ.info.resolution)

    def on_observation(self, msg, args) -> None:
        layer, src = args
        frame = strip_frame(src.sensor_frame or msg.header.frame_id)
        if not frame:
            rospy.logwarn_throttle(5.0, "move_base: %s: %s message without frame_id ignored", self.name, src.name)
            return
        scan = None
        try:
            if isinstance(msg, LaserScan):
                if not (msg.range_max > 0 and math.isfinite(msg.angle_increment)):
                    raise ValueError("malformed LaserScan (range_max/angle_increment)")
                scan = np.asarray(msg.ranges, dtype=float)
                nan = int(np.isnan(scan).sum())
                if nan and nan >= 0.9 * len(scan):
                    rospy.logwarn_throttle(5.0, "move_base: %s: %s: %d of %d beams are NaN: the scan "
                                           "marks and clears almost nothing", self.name, src.name, nan,
                                           len(scan))
            elif isinstance(msg, PointCloud):
                pts = np.array([[p.x, p.y, p.z] for p in msg.points], dtype=float).reshape(-1, 3)
            else:
                from sensor_msgs import point_cloud2
                pts = np.array(list(point_cloud2.read_points(msg, ("x", "y", "z"), skip_nans=True)),
                               dtype=float).reshape(-1, 3)
        except ValueError as err:
            rospy.logwarn_throttle(5.0, "move_base: %s: %s: %s", self.name, src.name, err)
            return
        try:
            t = self.tf.lookup_transform(self.config.global_frame, frame, msg.header.stamp,
                                         rospy.Duration(0.1))
        except TF_ERRORS as err:
            rospy.logwarn_throttle(5.0, "move_base: %s: no transform %s <- %s for %s: %s", self.name,
                                   self.config.global_frame, frame, src.name, err)
            return
        m = transform_to_matrix(t)
        stamp, now = msg.header.stamp.to_sec(), rospy.Time.now().to_sec()
        with self.lock:
            if scan is not None:    # projected, and its clearing limited to its fan, by the layer
                layer.add_scan(src.name, scan, msg.angle_min, msg.angle_increment, msg.range_min,
                               msg.range_max, m, stamp, now, angle_max=msg.angle_max)
            else:
                origin = m[:3, 3]
                layer.add_observation(src.name, origin, pts @ m[:3, :3].T + origin, stamp, now)

    # pose ---------------------------------------------------------------------------------------
    def get_robot_pose(self) -> Optional[Tuple[float, float, float]]:
        """Robot (x, y, yaw) in the global frame, None when tf has none younger than transform_tolerance."""
        try:
            t = self.tf.lookup_transform(self.config.global_frame, self.config.robot_base_frame,
                                         rospy.Time(0), rospy.Duration(0.05))
        except TF_ERRORS as err:
            rospy.logwarn_throttle(5.0, "move_base: %s: no robot pose %s <- %s: %s", self.name,
                                   self.config.global_frame, self.config.robot_base_frame, err)
            return None
        age = (rospy.Time.now() - t.header.stamp).to_sec()
        if age > self.config.transform_tolerance:
            rospy.logwarn_throttle(5.0, "move_base: %s: the robot pose %s <- %s is %.2f s old (> "
                                   "transform_tolerance %.2f s)", self.name, self.config.global_frame,
                                   self.config.robot_base_frame, age, self.config.transform_tolerance)
            return None
        return transform_to_pose2d(t)

    # update / publish ---------------------------------------------------------------------------
    def update(self, _event=None) -> None:
        if self.stopped:
            return
        pose = self.get_robot_pose()
        if pose is None:
            return
        with self.lock:
            self.robot_pose = pose
            if not self.costmap.initialized:
                rospy.logwarn_throttle(10.0, "move_base: %s: waiting for the map on '%s'", self.name,
                                       self.costmap.layers_of("static")[0].config.map_topic)
            self.costmap.update_map(pose[0], pose[1], pose[2], rospy.Time.now().to_sec())
            warnings = self.costmap.drain_warnings()
        for w in warnings:
            rospy.logwarn_throttle(5.0, "move_base: %s: %s", self.name, w)

    def publish(self, _event=None) -> None:
        """costmap and footprint, each only when someone subscribes it (building the costmap's
        message costs ~1 ms per 10^5 cells; the latched costmap goes to a late subscriber at once:
        on_costmap_subscriber)."""
        if self.stopped:
            return
        want_grid = self.costmap_pub.get_num_connections() > 0
        want_fp = self.footprint_pub.get_num_connections() > 0
        if not (want_grid or want_fp):
            return
        now = rospy.Time.now()
        with self.lock:
            info = self.costmap.master.info
            values = to_occupancy_values(self.costmap.master.data) if want_grid else None
            pose = self.robot_pose
            fp = self.costmap.oriented_footprint(*pose) if pose is not None and want_fp else None
        msg = OccupancyGridArray()
        msg.header.stamp = now
        msg.header.frame_id = self.config.global_frame
        if values is not None:
            msg.info = grid_info_to_metadata(info, now)
            msg.data = values.ravel()
            self.costmap_pub.publish(msg)
        if fp is not None:
            poly = PolygonStamped()
            poly.header = msg.header
            poly.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in fp]
            self.footprint_pub.publish(poly)

    def on_costmap_subscriber(self) -> None:
        """A subscriber connected to the latched costmap topic: publish the current grid (the
        latch may hold an old one, or none, since nobody subscribed before)."""
        if getattr(self, "publish_timer", None) is None or self.stopped:   # not set up yet / never
            return
        try:
            self.publish()
        except Exception as err:     # in rospy's connection thread: log, never raise
            rospy.logwarn_throttle(5.0, "move_base: %s: publishing the costmap to a new subscriber "
                                   "failed: %r", self.name, err)

    def reset(self) -> None:
        with self.lock:
            self.costmap.reset()

    def is_current(self) -> bool:
        with self.lock:
            return self.costmap.is_current(rospy.Time.now().to_sec())

    def stop(self) -> None:
        self.stopped = True

    def start(self) -> None:
        self.stopped = False
