"""ROS adapter for :mod:`diffbot_nav_py.amcl`: the ``amcl`` node, drop-in for amcl's amcl_node.

Subscribes ``scan`` (sensor_msgs/LaserScan), ``initialpose`` (PoseWithCovarianceStamped) and,
with ~use_map_topic, ``map`` (else calls ``static_map`` until it answers); publishes
``amcl_pose`` (latched), ``particlecloud`` (latched) and ``/diagnostics``; broadcasts
map -> odom post-dated by ~transform_tolerance on every scan; offers ``global_localization``,
``request_nomotion_update`` and ``set_map``. Parameters: upstream amcl's, see AmclConfig.
diffbot extension: with ~use_odom_covariance it also subscribes ``odom`` (nav_msgs/Odometry) and
widens its motion noise while the odometry reports a larger x/y pose covariance than nominal
(base_controller inflates it on wheel slip).
"""
from __future__ import annotations

import math
import struct
import threading
import time
import xmlrpc.client
from typing import Dict, Optional, Tuple

import numpy as np
import rosgraph
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.srv import GetMap, SetMap, SetMapResponse
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Empty, EmptyResponse

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion
from diffbot_base import geometry
from diffbot_base.geometry import compose, matrix_to_yaw, quaternion_to_matrix, relative, strip_frame
from diffbot_base.ros.tf import TF_ERRORS, OthersTransformListener, lookup_pose2d, transform_to_pose2d
from diffbot_base.ros import load_config

from ..amcl.config import AmclConfig
from ..amcl.localizer import Localizer
from ..amcl.sensor import beam_bearings, prepare_scan
from ..conversions import msg_to_occupancy_map

NO_SCAN_WARNING = 15.0  # [s] as upstream's check_laser_timer


class PackedPoseArray(PoseArray):
    """A geometry_msgs/PoseArray of particles (N, 3) [x, y, yaw], serialised from numpy.

    genpy serialises PoseArray with a Python loop over Pose objects (tens of ms for 5000
    particles); this writes the same wire format (header, uint32 count, count x 7 float64
    position/orientation) in one ``tobytes``, and only when it is serialised: rospy keeps a
    latched message unserialised until someone subscribes. Subscribers receive an ordinary
    PoseArray.
    """

    __slots__ = ("particles",)

    def __init__(self, particles: np.ndarray) -> None:
        super().__init__()
        self.particles = particles

    @property
    def packed(self) -> np.ndarray:
        """(N, 7) little-endian float64: x, y, z = 0, qx = qy = 0, qz, qw."""
        p = self.particles
        packed = np.zeros((p.shape[0], 7), dtype="<f8")
        packed[:, 0], packed[:, 1] = p[:, 0], p[:, 1]
        half = 0.5 * p[:, 2]
        packed[:, 5], packed[:, 6] = np.sin(half), np.cos(half)
        return packed

    def serialize(self, buff) -> None:
        self.header.serialize(buff)
        buff.write(struct.pack("<I", self.particles.shape[0]))
        buff.write(self.packed.tobytes())


def read_config() -> AmclConfig:
    """~ parameters -> AmclConfig (diffbot_base.ros.load_config); NaN initial poses are dropped with a
    warning first (as upstream)."""
    params = dict(rospy.get_param("~", {}) or {})
    for key in ("initial_pose_x", "initial_pose_y", "initial_pose_a",
                "initial_cov_xx", "initial_cov_yy", "initial_cov_aa"):
        value = params.get(key)
        if isinstance(value, float) and not math.isfinite(value):
            rospy.logwarn("amcl: ignoring NaN/inf in ~%s", key)
            params.pop(key)
    return load_config(AmclConfig, "amcl", params=params)


class AmclNode:
    def __init__(self) -> None:
        self.config = cfg = read_config()
        self.localizer = Localizer(cfg)
        self.lock = threading.RLock()
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        # amcl looks up odom -> base and base -> laser only: its own map -> odom broadcasts
        # (one per scan) are dropped undecoded
        self.tf_listener = OthersTransformListener(self.tf_buffer)
        self.tf_broadcaster = tf2_ros.TransformBroadcaster()
        self.laser_poses: Dict[str, Tuple[Tuple[float, float, float], np.ndarray]] = {}
        self.laser_tf: Dict[str, tuple] = {}   # the laser transform each pose was computed from
        self.bearings: Dict[tuple, np.ndarray] = {}  # base-frame bearings per scan geometry
        self.latest_odom: Optional[Tuple[float, float, float]] = None
        self.last_pose_msg: Optional[PoseWithCovarianceStamped] = None
        self.last_scan_stamp = rospy.Time(0)
        self.last_scan_wall = rospy.Time.now()
        self.last_cloud_time = -math.inf  # [s] ROS time
        self.last_save_time = rospy.get_time()
        self.last_diag_time = -math.inf
        self.master = None              # XML-RPC proxy of the master, for saving the pose
        self.map_odom_tf = TransformStamped()   # re-sent on every scan: fields filled in place
        self.map_odom_tf.header.frame_id = cfg.global_frame_id
        self.map_odom_tf.child_frame_id = cfg.odom_frame_id
        self.tolerance = rospy.Duration(cfg.transform_tolerance)
        self.sent_first_transform = False
        self.map_received = False
        self.pose_pub = rospy.Publisher("amcl_pose", PoseWithCovarianceStamped, queue_size=2, latch=True)
        self.cloud_pub = rospy.Publisher("particlecloud", PoseArray, queue_size=2, latch=True)
        self.diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=1)
        rospy.Service("global_localization", Empty, self.on_global_localization)
        rospy.Service("request_nomotion_update", Empty, self.on_nomotion_update)
        rospy.Service("set_map", SetMap, self.on_set_map)
        rospy.Subscriber("initialpose", PoseWithCovarianceStamped, self.on_initial_pose, queue_size=2)
        if cfg.use_map_topic:
            rospy.Subscriber("map", OccupancyGrid, self.on_map, queue_size=1)
            rospy.loginfo("amcl: subscribed to map topic")
        else:
            threading.Thread(target=self.request_map, daemon=True).start()
        self.odom_scaled = False          # the last odometry covariance widened the motion noise
        self.odom_cov_received = False
        if cfg.use_odom_covariance:
            rospy.Subscriber("odom", Odometry, self.on_odom, queue_size=20)
            rospy.loginfo("amcl: use_odom_covariance: motion noise follows the pose covariance on %s "
                          "(nominal %g m^2, at most %gx)", rospy.resolve_name("odom"),
                          cfg.odom_covariance_nominal, cfg.odom_covariance_max_scale)
        # numpy_msg: the ranges arrive as one float32 array, not a tuple of floats
        rospy.Subscriber("scan", numpy_msg(LaserScan), self.on_scan, queue_size=1, buff_size=1 << 22)
        threading.Thread(target=self.watch_scans, daemon=True).start()

    # ------------------------------------------------------------------ map
    def request_map(self) -> None:
        rospy.loginfo("amcl: requesting the map...")
        get_map = rospy.ServiceProxy("static_map", GetMap)
        while not rospy.is_shutdown():
            try:
                get_map.wait_for_service(timeout=2.0)
                resp = get_map()
                self.on_map(resp.map)
                return
            except (rospy.ServiceException, rospy.ROSException) as err:
                rospy.logwarn_throttle(10.0, "amcl: request for map failed (%s); trying again...", err)
                time.sleep(0.5)  # wall time: a paused sim clock must not stop the retries

    def on_map(self, msg: OccupancyGrid) -> None:
        if self.config.first_map_only and self.map_received:
            rospy.logdebug("amcl: first_map_only: ignoring a new map")
            return
        self.install_map(msg)

    def install_map(self, msg: OccupancyGrid) -> bool:
        try:
            occupancy_map = msg_to_occupancy_map(msg)
        except ValueError as err:
            rospy.logerr("amcl: map rejected: %s", err)
            return False
        frame = strip_frame(msg.header.frame_id)
        if frame != self.config.global_frame_id:
            rospy.logwarn("amcl: frame_id of map received: '%s' doesn't match global_frame_id: '%s'. "
                          "This could cause issues with reading published topics",
                          frame, self.config.global_frame_id)
        rospy.loginfo("amcl: received a %d X %d map @ %.3f m/pix", msg.info.width, msg.info.height,
                      msg.info.resolution)
        with self.lock:
            for warning in self.localizer.set_map(occupancy_map):
                rospy.logwarn("amcl: %s", warning)
            self.map_received = True
        self.publish_cloud(force=True)
        return True

    # ------------------------------------------------------------------ services and initial pose
    def on_global_localization(self, _req) -> EmptyResponse:
        with self.lock:
            if self.localizer.global_localization():
                rospy.loginfo("amcl: initializing with uniform distribution")
            else:
                rospy.logwarn("amcl: global_localization called before a map was received; ignored")
        self.publish_cloud(force=True)
        return EmptyResponse()

    def on_nomotion_update(self, _req) -> EmptyResponse:
        with self.lock:
            self.localizer.request_nomotion_update()
        rospy.loginfo("amcl: requesting no-motion update")
        return EmptyResponse()

    def on_set_map(self, req) -> SetMapResponse:
        if not self.install_map(req.map):
            return SetMapResponse(success=False)
        self.on_initial_pose(req.initial_pose)
        if self.config.force_update_after_set_map:
            with self.lock:
                self.localizer.request_nomotion_update()
        return SetMapResponse(success=True)

    def odom_pose(self, stamp: rospy.Time, timeout: float) -> Optional[Tuple[float, float, float]]:
        """odom -> base at ``stamp`` (latest when zero) as (x, y, yaw), None on a tf error."""
        return lookup_pose2d(self.tf_buffer, self.config.odom_frame_id, self.config.base_frame_id, stamp, timeout)

    def on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        frame = strip_frame(msg.header.frame_id)
        if not frame:
            rospy.logwarn("amcl: received initial pose with empty frame_id. You should always supply a frame_id.")
        elif frame != self.config.global_frame_id:
            rospy.logwarn("amcl: ignoring initial pose in frame \"%s\"; initial poses must be in the "
                          "global frame, \"%s\"", frame, self.config.global_frame_id)
            return
        p = msg.pose.pose
        pose = (p.position.x, p.position.y, quaternion_to_yaw(p.orientation))
        # a pose stamped in the past: add the odometric motion since then
        if not msg.header.stamp.is_zero():
            try:
                then = self.odom_pose(msg.header.stamp, 0.5)
                now = self.odom_pose(rospy.Time(0), 0.0)
                pose = compose(pose, relative(then, now))
            except TF_ERRORS as err:
                if self.sent_first_transform:
                    rospy.logwarn("amcl: failed to transform initial pose in time (%s)", err)
        c = msg.pose.covariance
        cov = np.array([[c[0], c[1], 0.0], [c[6], c[7], 0.0], [0.0, 0.0, c[35]]])
        with self.lock:
            ok, message = self.localizer.set_initial_pose(pose, cov)
        (rospy.loginfo if ok else rospy.logwarn)("amcl: %s", message)
        if ok:
            self.publish_cloud(force=True)

    # ------------------------------------------------------------------ odometry covariance
    def on_odom(self, msg: Odometry) -> None:
        c = msg.pose.covariance
        var_x, var_y = c[0], c[7]
        with self.lock:
            ok = self.localizer.set_odometry_covariance(var_x, var_y)
            scale = self.localizer.odom_noise_latest
        if not ok:
            rospy.logwarn_throttle(10.0, "amcl: odometry pose covariance x/y (%r, %r) on %s is not "
                                   "finite and >= 0; ignored", var_x, var_y, rospy.resolve_name("odom"))
            return
        self.odom_cov_received = True
        scaled = scale > 1.0
        if scaled != self.odom_scaled:
            self.odom_scaled = scaled
            if scaled:
                rospy.logwarn("amcl: odometry reports x/y variance %.3g / %.3g m^2 (nominal %g): "
                              "motion noise x%.1f", var_x, var_y, self.config.odom_covariance_nominal, scale)
            else:
                rospy.loginfo("amcl: odometry covariance back to nominal: motion noise x1")

    # ------------------------------------------------------------------ scans
    def laser_pose(self, frame: str):
        """Laser pose in the base frame (x, y, yaw) and its 3x3 rotation; refreshed, else cached."""
        try:
            if frame in self.laser_poses:     # the latest, without waiting
                t = self.tf_buffer.lookup_transform_core(self.config.base_frame_id, frame, rospy.Time(0)).transform
            else:
                t = self.tf_buffer.lookup_transform(self.config.base_frame_id, frame, rospy.Time(0),
                                                    rospy.Duration(0.5)).transform
            p, q = t.translation, t.rotation
            key = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
            if self.laser_tf.get(frame) != key:   # (a fixed mount: computed once)
                rot = quaternion_to_matrix(q.x, q.y, q.z, q.w)
                self.laser_poses[frame] = ((p.x, p.y, matrix_to_yaw(rot)), rot)
                self.laser_tf[frame] = key
        except TF_ERRORS as err:
            if frame not in self.laser_poses:
                rospy.logwarn_throttle(5.0, "amcl: no transform from laser frame '%s' to '%s' (%s); "
                                       "scan ignored", frame, self.config.base_frame_id, err)
                return None
        return self.laser_poses[frame]

    def odom_pose_at_scan(self, stamp: rospy.Time) -> Tuple[float, float, float]:
        """odom -> base at a scan's stamp: at once when the buffer has it (the usual case), else
        waiting up to ~tf_timeout (lookup_pose2d); raises one of TF_ERRORS."""
        cfg = self.config
        try:
            return transform_to_pose2d(self.tf_buffer.lookup_transform_core(
                cfg.odom_frame_id, cfg.base_frame_id, stamp))
        except TF_ERRORS:
            return self.odom_pose(stamp, cfg.tf_timeout)

    def scan_bearings(self, frame: str, msg, count: int, rot: np.ndarray) -> np.ndarray:
        """Base-frame bearings of a scan's beams, computed once per scan geometry and mount."""
        key = (frame, msg.angle_min, msg.angle_increment, count, rot.tobytes())
        bearings = self.bearings.get(key)
        if bearings is None:
            bearings = beam_bearings(msg.angle_min, msg.angle_increment, count, rot)
            bearings.flags.writeable = False
            if len(self.bearings) > 16:
                self.bearings.clear()
            self.bearings[key] = bearings
        return bearings

    def on_scan(self, msg: LaserScan) -> None:
        cfg = self.config
        self.last_scan_wall = rospy.Time.now()
        if self.localizer.filter is None:
            rospy.logwarn_throttle(10.0, "amcl: no map received yet; scan ignored")
            return
        stamp = msg.header.stamp if not msg.header.stamp.is_zero() else self.last_scan_wall
        if stamp + rospy.Duration(1.0) < self.last_scan_stamp:
            rospy.logwarn("amcl: scan time jumped back by %.1f s (bag loop or simulator reset); "
                          "restarting from the current cloud", (self.last_scan_stamp - stamp).to_sec())
            with self.lock:
                self.localizer.pf_init = False
        self.last_scan_stamp = stamp
        frame = strip_frame(msg.header.frame_id)
        if not frame:
            rospy.logwarn_throttle(5.0, "amcl: scan with an empty frame_id ignored")
            return
        count = len(msg.ranges)
        if count == 0:
            rospy.logwarn_throttle(5.0, "amcl: empty scan ignored")
            self.resend_transform(stamp)
            return
        laser = self.laser_pose(frame)
        if laser is None:
            return
        try:
            odom = self.odom_pose_at_scan(stamp)
        except TF_ERRORS as err:
            rospy.logwarn_throttle(5.0, "amcl: couldn't determine the robot's pose (%s -> %s) for the "
                                   "scan at %.3f: %s", cfg.odom_frame_id, cfg.base_frame_id,
                                   stamp.to_sec(), err)
            return
        pose, rot = laser
        # on every scan, not only those the filter takes: a blind sensor is said while standing
        # still (prepare_scan keeps NaN/Inf and makes finite readings at most range_max)
        if not np.isfinite(msg.ranges).any():
            rospy.logwarn_throttle(10.0, "amcl: scan has no finite range (all NaN/Inf)")

        def laser_data():
            """The scan as the filter takes it: built only when the filter updates (upstream)."""
            bearings = self.scan_bearings(frame, msg, count, rot)
            return prepare_scan(msg.ranges, bearings, msg.range_min, msg.range_max,
                                cfg.laser_min_range, cfg.laser_max_range, pose)
        with self.lock:
            self.latest_odom = odom
            try:
                out = self.localizer.process_scan(odom, laser_data)
            except ValueError as err:
                rospy.logwarn_throttle(5.0, "amcl: bad scan ignored: %s", err)
                return
            estimate = out.estimate
        if out.publish_pose and estimate is not None:
            self.publish_pose(estimate, stamp)
        if out.updated:
            self.publish_cloud()
        self.resend_transform(stamp)
        now = self.last_scan_wall.to_sec()
        self.maybe_save_pose(now)
        self.publish_diagnostics(now)

    def resend_transform(self, stamp: rospy.Time) -> None:
        map_odom = self.localizer.map_odom
        if map_odom is None or not self.config.tf_broadcast:
            return
        t = self.map_odom_tf      # (publish serialises it at once: reusing it is safe)
        t.header.stamp = stamp + self.tolerance
        t.transform.translation.x, t.transform.translation.y = map_odom[0], map_odom[1]
        q = t.transform.rotation
        q.x, q.y, q.z, q.w = geometry.yaw_to_quaternion(map_odom[2])
        self.tf_broadcaster.sendTransform(t)
        self.sent_first_transform = True

    # ------------------------------------------------------------------ outputs
    def publish_pose(self, estimate, stamp: rospy.Time) -> None:
        msg = PoseWithCovarianceStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self.config.global_frame_id
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(estimate.mean[0]), float(estimate.mean[1])
        msg.pose.pose.orientation = yaw_to_quaternion(float(estimate.mean[2]))
        cov = estimate.cov if self.config.publish_cluster_covariance else estimate.set_cov
        c = [0.0] * 36
        c[0], c[1], c[6], c[7] = cov[0, 0], cov[0, 1], cov[1, 0], cov[1, 1]
        c[35] = cov[2, 2] if math.isfinite(cov[2, 2]) else 1e9
        msg.pose.covariance = [float(v) for v in c]
        self.last_pose_msg = msg
        self.pose_pub.publish(msg)
        rospy.logdebug("amcl: new pose: %.3f %.3f %.3f", estimate.mean[0], estimate.mean[1], estimate.mean[2])

    def publish_cloud(self, force: bool = False) -> None:
        now = rospy.Time.now()
        rate = self.config.gui_publish_rate
        if not force and rate > 0.0 and now.to_sec() - self.last_cloud_time < 1.0 / rate:
            return
        with self.lock:
            if self.localizer.filter is None:
                return
            # the filter replaces its particle array on resampling and moves it in place in
            # the motion update: a copy (the poses are built only if someone subscribes)
            particles = self.localizer.filter.particles.copy()
        self.last_cloud_time = now.to_sec()
        msg = PackedPoseArray(particles)
        msg.header.stamp = now
        msg.header.frame_id = self.config.global_frame_id
        self.cloud_pub.publish(msg)

    def maybe_save_pose(self, now: float) -> None:
        """Every 1 / ~save_pose_rate s of ROS time: the pose and covariance to ~initial_pose_*
        and ~initial_cov_* (one XML-RPC round trip for the six: a multicall)."""
        rate = self.config.save_pose_rate
        if rate <= 0.0 or now - self.last_save_time < 1.0 / rate:
            return
        with self.lock:
            pose = self.localizer.pose_in_map(self.latest_odom) if self.latest_odom else None
        if pose is None or self.last_pose_msg is None:
            return
        self.last_save_time = now
        c = self.last_pose_msg.pose.covariance
        values = (("initial_pose_x", pose[0]), ("initial_pose_y", pose[1]), ("initial_pose_a", pose[2]),
                  ("initial_cov_xx", c[0]), ("initial_cov_yy", c[7]), ("initial_cov_aa", c[35]))
        try:
            if self.master is None:
                self.master = xmlrpc.client.ServerProxy(rosgraph.get_master_uri())
            calls = xmlrpc.client.MultiCall(self.master)
            caller = rospy.get_caller_id()
            for name, value in values:
                calls.setParam(caller, rospy.resolve_name("~" + name), float(value))
            for code, message, _ in calls():
                if code != 1:
                    raise rospy.ROSException(message)
        except (OSError, xmlrpc.client.Error, rospy.ROSException) as err:
            self.master = None
            rospy.logwarn_throttle(60.0, "amcl: could not save the pose to the parameter server: %s", err)

    def publish_diagnostics(self, now: float) -> None:
        if self.last_pose_msg is None or now - self.last_diag_time < 1.0:
            return
        self.last_diag_time = now
        cfg = self.config
        c = self.last_pose_msg.pose.covariance
        std = [math.sqrt(max(0.0, c[i])) for i in (0, 7, 35)]
        levels = [cfg.std_warn_level_x, cfg.std_warn_level_y, cfg.std_warn_level_yaw]
        status = DiagnosticStatus(name=f"{rospy.get_name().lstrip('/')}: Standard deviation",
                                  hardware_id="None")
        too_large = any(s > level for s, level in zip(std, levels))
        status.level = DiagnosticStatus.WARN if too_large else DiagnosticStatus.OK
        status.message = "Too large" if too_large else "OK"
        status.values = [KeyValue(k, f"{v:g}") for k, v in zip(
            ("std_x", "std_y", "std_yaw", "std_warn_level_x", "std_warn_level_y", "std_warn_level_yaw"),
            std + levels)]
        if cfg.use_odom_covariance:
            status.values.append(KeyValue("odom_noise_scale", f"{self.localizer.last_noise_scale:g}"))
        msg = DiagnosticArray()
        msg.header.stamp = rospy.Time.from_sec(now)
        msg.status = [status]
        self.diag_pub.publish(msg)

    def watch_scans(self) -> None:
        """check_scans every NO_SCAN_WARNING s of ROS time, as upstream's timer. Polled once a
        wall second: a rospy.Timer in simulated time wakes on every /clock message (100 Hz
        from rosbag play), which cost more CPU than the rest of the idle node."""
        last = rospy.get_time()
        while not rospy.is_shutdown():
            time.sleep(1.0)
            now = rospy.get_time()
            if now < last:                   # time jumped back (bag loop, simulator reset)
                last = now
            elif now - last >= NO_SCAN_WARNING:
                last = now
                self.check_scans()

    def check_scans(self, _event=None) -> None:
        idle = (rospy.Time.now() - self.last_scan_wall).to_sec()
        if self.config.use_odom_covariance and not self.odom_cov_received:
            rospy.logwarn("amcl: use_odom_covariance is set but nothing arrived on %s: the motion "
                          "noise stays as the alphas say", rospy.resolve_name("odom"))
        if idle > NO_SCAN_WARNING:
            rospy.logwarn("amcl: no laser scan received (and thus no pose updates have been published) "
                          "for %.1f seconds. Verify that data is being published on the %s topic.",
                          idle, rospy.resolve_name("scan"))


def main() -> None:
    rospy.init_node("amcl")
    AmclNode()
    rospy.spin()
