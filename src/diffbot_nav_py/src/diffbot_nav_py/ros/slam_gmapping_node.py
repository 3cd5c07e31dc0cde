"""``slam_gmapping``: drop-in for gmapping's slam_gmapping node (wiki.ros.org/gmapping).

Subscribes ``scan`` (sensor_msgs/LaserScan) and tf (odom_frame → base_frame at each scan stamp,
base_frame → the scan's frame); publishes latched ``map`` (nav_msgs/OccupancyGrid) and
``map_metadata``, latched ``~entropy`` (std_msgs/Float64, when > 0), serves ``dynamic_map``
(nav_msgs/GetMap) and broadcasts tf ``map_frame → odom_frame`` every
``transform_publish_period`` stamped now + ``tf_delay`` (like upstream). Private parameters are
gmapping's (see :class:`diffbot_nav_py.slam.config.GmappingConfig`).

Robustness beyond upstream: scans with another beam count or field of view are used (the beam
angles are recomputed), a laser mounted rotated or upside down is handled through its full tf
rotation, a tilted laser is used with a warning instead of refused, scans whose tf is late wait
up to 0.5 s for it and are then dropped with a throttled warning, scans older than the last
processed one are dropped, and a clock jump backwards (a bag restarted) restarts the map.
"""
from __future__ import annotations

import threading
import warnings
from typing import Dict, Optional, Tuple

import numpy as np
import rospy
import tf2_ros
from rospy.numpy_msg import numpy_msg
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap, GetMapResponse
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Float64
from tf2_msgs.msg import TFMessage

from diffbot_base.conversions import yaw_to_quaternion
from diffbot_base.geometry import strip_frame
from diffbot_base.ros import load_config
from diffbot_base.ros.tf import TF_ERRORS, OthersTransformListener, lookup_pose2d

from ..conversions import grid_info_to_metadata
from ..slam.config import GmappingConfig
from ..slam.rbpf import GridSlam
from ..slam.scan import LaserGeometry, Scan, laser_geometry

NODE = "slam_gmapping"
TF_WAIT = 0.5          # s a scan waits for its odometry transform (upstream: tf MessageFilter)
TILT_WARN = 0.05       # rad of laser tilt above which the scan plane is reported as not level
LOOKUP_ERRORS = TF_ERRORS + (tf2_ros.TransformException,)
# the map and the scans travel as numpy arrays (rospy.numpy_msg: the same wire format and md5):
# a 4000 x 4000 map as a list of Python ints cost 0.3 s and ~250 MB at each publication
NumpyOccupancyGrid = numpy_msg(OccupancyGrid)
NumpyGetMapResponse = numpy_msg(GetMapResponse)
NumpyLaserScan = numpy_msg(LaserScan)
# genpy's serialize_numpy calls ndarray.tostring(), deprecated in numpy >= 1.19 (same bytes)
warnings.filterwarnings("ignore", message=r".*tostring", category=DeprecationWarning)


def map_message(occupancy_map, frame_id: str, stamp) -> OccupancyGrid:
    """nav_msgs/OccupancyGrid (numpy_msg) of a map: row-major, row 0 at the origin, data int8 array."""
    msg = NumpyOccupancyGrid()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.info = grid_info_to_metadata(occupancy_map.info, stamp)
    msg.data = np.ascontiguousarray(occupancy_map.data, dtype=np.int8).reshape(-1)
    return msg


class SlamGmappingNode:
    """The adapter of a SLAM mapper; slam_karto's subclasses it with its own ``name``,
    ``config_class``, ``slam_class``, node-specific outputs (:meth:`_advertise`) and ``on_scan``."""
    name = NODE      # in the log lines and the parameter namespace; slam_karto's adapter sets its own
    config_class = GmappingConfig     # the private parameters
    slam_class = GridSlam             # the mapper, built from the config (again at a restart)

    def __init__(self) -> None:
        self.config = load_config(self.config_class, self.name)
        self.lock = threading.Lock()
        self.slam = self.slam_class(self.config)
        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        # its own map -> odom broadcasts are of no use to its lookups: not decoded again
        self.tf_listener = OthersTransformListener(self.tf_buffer)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
        # one message, updated in place at each broadcast (rospy serialises it in publish())
        t = TransformStamped()
        t.header.frame_id = self.config.map_frame
        t.child_frame_id = self.config.odom_frame
        self.tf_msg = TFMessage([t])
        self.map_pub = rospy.Publisher("map", NumpyOccupancyGrid, queue_size=1, latch=True)
        self.meta_pub = rospy.Publisher("map_metadata", MapMetaData, queue_size=1, latch=True)
        self._advertise()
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

    def _advertise(self) -> None:
        """The node's own outputs besides map, map_metadata and tf (before the scans come in)."""
        self.entropy_pub = rospy.Publisher("~entropy", Float64, queue_size=1, latch=True)

    # tf ------------------------------------------------------------------------------------
    def _laser_pose(self, frame: str, stamp: rospy.Time):
        """(translation, quaternion) of the laser in base_frame, looked up once per frame."""
        if frame in self.laser_poses:
            return self.laser_poses[frame]
        base = self.config.base_frame
        try:
            t = self.tf_buffer.lookup_transform(base, frame, stamp, rospy.Duration(TF_WAIT))
        except LOOKUP_ERRORS:
            t = self.tf_buffer.lookup_transform(base, frame, rospy.Time(0))   # latest; raises if none
        tr, q = t.transform.translation, t.transform.rotation
        pose = ((tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w))
        self.laser_poses[frame] = pose
        rospy.loginfo("%s: laser frame '%s' at (%.3f, %.3f, %.3f) in '%s'", self.name, frame, tr.x, tr.y, tr.z, base)
        return pose

    def _geometry(self, msg: LaserScan, frame: str) -> LaserGeometry:
        key = (frame, msg.angle_min, msg.angle_increment, len(msg.ranges))
        geometry = self.geometries.get(key)
        if geometry is None:
            translation, quaternion = self._laser_pose(frame, msg.header.stamp)
            geometry = laser_geometry(translation, quaternion, msg.angle_min, msg.angle_increment,
                                      len(msg.ranges))
            if geometry.tilt > TILT_WARN:
                rospy.logwarn("%s: laser '%s' is tilted by %.1f deg; its beams are projected on the "
                              "ground plane (upstream gmapping refuses a laser that is not level)",
                              self.name, frame, np.degrees(geometry.tilt))
            if geometry.upside_down:
                rospy.loginfo("%s: laser '%s' is mounted upside down", self.name, frame)
            if len(self.geometries) > 16:
                self.geometries.clear()
            self.geometries[key] = geometry
        return geometry

    def _odom_pose(self, stamp: rospy.Time) -> np.ndarray:
        return np.array(lookup_pose2d(self.tf_buffer, self.config.odom_frame, self.config.base_frame,
                                      stamp, TF_WAIT))

    # scans ---------------------------------------------------------------------------------
    def _reset(self) -> None:
        self.slam = self.slam_class(self.config)
        self.tf_buffer.clear()
        self.laser_poses.clear()
        self.geometries.clear()
        self.last_stamp = self.last_map_stamp = None
        self.map_to_odom = np.zeros(3)

    def scan_input(self, msg: LaserScan):
        """(scan, odom pose, stamp) of a LaserScan for the mapper, or None (throttled, malformed,
        older than the last one, or no transform: logged). A jump back in time by more than 1 s
        (a bag restarted) resets the mapper first."""
        self.scan_count += 1
        if (self.scan_count - 1) % self.config.throttle_scans:
            return None
        frame = strip_frame(msg.header.frame_id)
        if not frame:
            rospy.logwarn_throttle(5.0, "%s: scan without frame_id ignored", self.name)
            return None
        n = len(msg.ranges)
        if n == 0 or not all(np.isfinite([msg.angle_min, msg.angle_increment])) or \
                (n > 1 and msg.angle_increment == 0.0):
            rospy.logwarn_throttle(5.0, "%s: malformed scan ignored (%d ranges, angle_min %r, increment %r)",
                                   self.name, n, msg.angle_min, msg.angle_increment)
            return None
        stamp = msg.header.stamp
        # only this callback touches the filter's inputs; the lock guards what other threads read
        if self.last_stamp is not None and stamp < self.last_stamp:
            if (self.last_stamp - stamp).to_sec() > 1.0:
                rospy.logwarn("%s: time jumped back by %.1f s (bag restarted?); starting a new map",
                              self.name, (self.last_stamp - stamp).to_sec())
                with self.lock:
                    self._reset()
            else:
                rospy.logwarn_throttle(5.0, "%s: scan older than the last one processed ignored", self.name)
                return None
        try:
            geometry = self._geometry(msg, frame)
            odom = self._odom_pose(stamp)
        except LOOKUP_ERRORS as err:
            rospy.logwarn_throttle(5.0, "%s: no transform for the scan at %.3f, dropped: %s",
                                   self.name, stamp.to_sec(), err)
            return None
        except ValueError as err:
            rospy.logwarn_throttle(5.0, "%s: bad laser transform: %s", self.name, err)
            return None
        return Scan.from_geometry(geometry, np.asarray(msg.ranges, dtype=float), stamp.to_sec()), odom, stamp

    def on_scan(self, msg: LaserScan) -> None:
        inputs = self.scan_input(msg)
        if inputs is None:
            return
        scan, odom, stamp = inputs
        with self.lock:
            try:
                processed = self.slam.process(scan, odom, float(msg.range_min), float(msg.range_max))
            except ValueError as err:
                rospy.logwarn_throttle(5.0, "%s: scan not used: %s", self.name, err)
                return
            self.last_stamp = stamp
            if not processed:
                return
            self.map_to_odom = self.slam.map_to_odom()
            entropy = self.slam.entropy
            rospy.logdebug("%s: update %d, Neff %.1f, entropy %.3f", self.name, self.slam.updates,
                           self.slam.neff, entropy)
            publish_map = (self.last_map_stamp is None
                           or (stamp - self.last_map_stamp).to_sec() > self.config.map_update_interval)
            occupancy_map = self.slam.occupancy_map() if publish_map else None
            if publish_map:
                self.last_map_stamp = stamp
        if entropy > 0.0:
            self.entropy_pub.publish(Float64(entropy))
        if occupancy_map is not None and (self.map_thread is None or not self.map_thread.is_alive()):
            # the message conversion of a large map takes a while: not in the scan callback
            self.map_thread = threading.Thread(target=self.publish_map, args=(occupancy_map,), daemon=True)
            self.map_thread.start()

    # outputs -------------------------------------------------------------------------------
    def publish_map(self, occupancy_map) -> None:
        msg = map_message(occupancy_map, strip_frame(self.config.map_frame), rospy.Time.now())
        with self.lock:
            self.map_msg = msg
        self.meta_pub.publish(msg.info)
        self.map_pub.publish(msg)
        rospy.logdebug("%s: published a %d x %d map", self.name, msg.info.width, msg.info.height)

    def publish_transform(self, _event=None) -> None:
        now = rospy.Time.now()
        if now.is_zero():
            return     # sim time not running yet
        stamp = now + rospy.Duration(self.config.effective_tf_delay)
        if self.last_tf_stamp is not None and stamp <= self.last_tf_stamp:
            if (self.last_tf_stamp - stamp).to_sec() < 1.0:
                return     # the (sim) clock has not advanced: tf2 would reject a repeated stamp
        self.last_tf_stamp = stamp
        with self.lock:
            x, y, yaw = self.map_to_odom
        t = self.tf_msg.transforms[0]
        t.header.stamp = stamp
        t.transform.translation.x = float(x)
        t.transform.translation.y = float(y)
        t.transform.rotation = yaw_to_quaternion(float(yaw))
        self.tf_pub.publish(self.tf_msg)

    def on_dynamic_map(self, _req) -> GetMapResponse:
        with self.lock:
            msg = self.map_msg
        if msg is None:
            raise rospy.ServiceException("%s has no map yet" % self.name)
        return NumpyGetMapResponse(map=msg)


def main() -> None:
    rospy.init_node(NODE)
    SlamGmappingNode()
    rospy.spin()
