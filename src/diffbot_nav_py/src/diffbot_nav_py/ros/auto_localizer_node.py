"""``auto_localizer``: global localisation on request, and again when the robot is lost.

The ROS adapter of :class:`diffbot_nav_py.localization.auto_localizer.AutoLocalizer` (turn, global
correlative search over the map, legs where the candidates' views differ, accept only a place
clearly ahead of every other) and :class:`diffbot_nav_py.localization.lost.LostMonitor`.

- service ``localize`` (std_srvs/Trigger): cancels move_base's goals, turns, searches, drives legs
  as needed (``cmd_vel``: in navigation.launch into the safety layer), then publishes the place
  on ``initialpose`` (geometry_msgs/PoseWithCovarianceStamped, for amcl) and answers
  success + the reason; or answers failure with the clear reason after ``~timeout``;
- ``~candidates`` (geometry_msgs/PoseArray, latched) and ``~candidate_markers``
  (visualization_msgs/MarkerArray, latched): the places of the latest search with their scores,
  for RViz; progress on rosout;
- with ``~monitor`` (false; navigation.launch ``relocalize:=true``): while ``amcl_pose`` is sure of itself (position std below
  ``~lost_max_std``), the scans at the estimate in ``global_frame`` (tf, from amcl) are checked
  against the map; when they fit badly (``~lost_fit``) for ``~lost_time`` s while the robot moves,
  it is taken as lost (kidnapped, slipped): stopped (move_base's goals cancelled) and localised
  again;
- ``~localize_on_start`` (false): localise as soon as map, scans and odometry are there.

Subscribes ``scan`` (sensor_msgs/LaserScan, any mounting: beams turned into the base frame by tf),
``map`` (nav_msgs/OccupancyGrid, latched by map_server); tf ``odom_frame -> base_frame``.
Private parameters: those of AutoLocalizerConfig (turn_rate, speed, leg, timeout, accept_ratio,
min_score, ...) and those of :class:`NodeConfig`. A stale scan or odometry (``~input_timeout``)
stops the robot until both are back. amcl's own ``global_localization`` is untouched.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass, fields

import numpy as np
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalID
from geometry_msgs.msg import Pose, PoseArray, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import Marker, MarkerArray

from diffbot_base.conversions import yaw_to_quaternion
from diffbot_base.geometry import compose, strip_frame, wrap_angle
from diffbot_base.params import check_ranges, frame_field, ranged
from diffbot_base.ros import load_config
from diffbot_base.ros.tf import TF_ERRORS, lookup_pose2d, transform_to_matrix

from ..conversions import msg_to_occupancy_map
from ..localization.auto_localizer import FAILED, LOCALIZED, RUNNING, AutoLocalizer, AutoLocalizerConfig, map_search
from ..localization.lost import LostMonitor
from ..localization.scan_stitching import stitch_scans


@dataclass(frozen=True)
class NodeConfig:
    global_frame: str = frame_field("map", required=False)
    odom_frame: str = frame_field("odom", required=False)
    base_frame: str = frame_field("base_link", required=False)
    rate: float = ranged(10.0, gt=0)           # [Hz] command loop
    input_timeout: float = ranged(1.0, gt=0)   # [s] scan or odometry older than this: stand still
    localize_on_start: bool = False
    monitor: bool = False             # re-localise when the scans stop fitting at the estimate
    lost_fit: float = ranged(0.25, gt=0, lt=1)   # ... share of readings within 0.2 m of a wall
    lost_time: float = ranged(10.0, gt=0)        # [s] ... over this long
    lost_max_std: float = ranged(0.5, gt=0)      # [m] ... while amcl_pose is this sure (a wide cloud is searching, not lost)
    min_xy_std: float = ranged(0.1, gt=0)        # [m] floor of the initialpose's standard deviations
    min_yaw_std: float = ranged(math.radians(5.0), gt=0)   # [rad]
    cancel_topic: str = "move_base/cancel"

    def __post_init__(self) -> None:
        check_ranges(self)


NODE_KEYS = tuple(f.name for f in fields(NodeConfig))
ALGO_KEYS = tuple(f.name for f in fields(AutoLocalizerConfig))


class AutoLocalizerNode:
    def __init__(self) -> None:
        self.cfg = load_config(NodeConfig, "auto_localizer", ignore=ALGO_KEYS)
        self.algo_cfg = load_config(AutoLocalizerConfig, "auto_localizer", ignore=NODE_KEYS)
        self.lock = threading.Lock()
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.map = None
        self.search = None
        self.monitor = None
        self.session = None              # the AutoLocalizer while localising
        self.done = threading.Event()
        self.last_scan_t = None
        self.last_odom_t = None
        self.amcl_std = math.inf         # position std of the latest amcl_pose [m]
        self.recent = []                 # (t, beam origin in odom, headings, ranges): the lost check's window
        self.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.pose_pub = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=1, latch=True)
        self.cand_pub = rospy.Publisher("~candidates", PoseArray, queue_size=1, latch=True)
        self.marker_pub = rospy.Publisher("~candidate_markers", MarkerArray, queue_size=1, latch=True)
        self.cancel_pub = rospy.Publisher(self.cfg.cancel_topic, GoalID, queue_size=1)
        rospy.Subscriber("map", OccupancyGrid, self.on_map, queue_size=1)
        rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=1)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self.on_amcl_pose, queue_size=1)
        rospy.Service("localize", Trigger, self.on_localize)
        self.published_searches = 0
        rospy.Timer(rospy.Duration(1.0 / self.cfg.rate), self.step, reset=True)
        if self.cfg.localize_on_start:
            threading.Thread(target=self.localize_when_ready, daemon=True).start()

    # inputs -------------------------------------------------------------------------------
    def on_map(self, msg: OccupancyGrid) -> None:
        try:
            grid = msg_to_occupancy_map(msg)
            search = map_search(grid, self.algo_cfg)
        except ValueError as err:
            rospy.logerr("auto_localizer: map refused: %s", err)
            return
        with self.lock:
            self.map, self.search = grid, search
            self.monitor = LostMonitor(grid, self.cfg.lost_fit, self.cfg.lost_time)
        rospy.loginfo("auto_localizer: map %d x %d at %.3f m", grid.info.width, grid.info.height,
                      grid.info.resolution)

    def on_amcl_pose(self, msg: PoseWithCovarianceStamped) -> None:
        c = msg.pose.covariance
        self.amcl_std = math.sqrt(max(c[0], 0.0) + max(c[7], 0.0))

    def odom_pose(self, stamp=None, timeout: float = 0.0):
        return lookup_pose2d(self.tf, self.cfg.odom_frame, self.cfg.base_frame, stamp, timeout)

    def on_scan(self, msg: LaserScan) -> None:
        frame = strip_frame(msg.header.frame_id)
        # the odometry pose at the scan's own stamp: the depth camera's scans arrive a few tenths of
        # a second late, and at 0.4 rad/s of turning the latest pose would rotate every scan by
        # several degrees (16 deg seen in the simulator under load)
        stamp = msg.header.stamp if not msg.header.stamp.is_zero() else rospy.Time(0)
        try:
            mount = transform_to_matrix(self.tf.lookup_transform(self.cfg.base_frame, frame, rospy.Time(0)))
            odom = self.odom_pose(stamp, 0.2)
        except TF_ERRORS as err:
            rospy.logwarn_throttle(10.0, "auto_localizer: scan frame %r or odometry at the scan's stamp not in tf "
                                   "(%s): scan skipped", frame, err)
            return
        angles = msg.angle_min + msg.angle_increment * np.arange(len(msg.ranges))
        headings = np.arctan2(mount[1, 0] * np.cos(angles) + mount[1, 1] * np.sin(angles),
                              mount[0, 0] * np.cos(angles) + mount[0, 1] * np.sin(angles))
        ranges = np.asarray(msg.ranges, dtype=float)
        now = rospy.get_time()
        with self.lock:
            self.last_scan_t = now
            session, monitor = self.session, self.monitor
        origin = (float(mount[0, 3]), float(mount[1, 3]), 0.0)      # where the beams start, base frame
        if session is not None:
            session.set_sensor_mount(origin)
            session.add_scan(now, odom, headings, ranges)
            return
        if not self.cfg.monitor or monitor is None:
            return
        if self.amcl_std > self.cfg.lost_max_std:
            monitor.reset()              # amcl is still searching (or not there): not a lost robot
            return
        try:
            estimate = lookup_pose2d(self.tf, self.cfg.global_frame, self.cfg.base_frame, stamp, 0.2)
        except TF_ERRORS:
            return                       # not localised yet: nothing to check
        with self.lock:
            self.recent.append((now, compose(odom, origin), headings, ranges))
            while self.recent and now - self.recent[0][0] > self.cfg.lost_time:
                self.recent.pop(0)
        if monitor.add(now, compose(estimate, origin), headings, ranges):
            share = monitor.share() or 0.0
            monitor.reset()
            elsewhere = self.better_place_elsewhere(estimate, odom)
            if elsewhere is None:
                rospy.loginfo("auto_localizer: the scans fit the map at the estimate poorly (%.0f%% < %.0f%% for %.0f s), "
                              "but no other place fits them clearly better: not lost", 100.0 * share,
                              100.0 * self.cfg.lost_fit, self.cfg.lost_time)
                return
            rospy.logwarn("auto_localizer: the scans have not fitted the map at the estimate for %.0f s "
                          "(%.0f%% < %.0f%%) and %s: the robot is lost; stopping and localising again",
                          self.cfg.lost_time, 100.0 * share, 100.0 * self.cfg.lost_fit, elsewhere)
            threading.Thread(target=self.localize, daemon=True).start()

    def better_place_elsewhere(self, estimate, odom):
        """Why the last ``lost_time`` s of scans fit another place clearly better than amcl's
        estimate (by the localize rule: ratio and margin), or None if they do not."""
        with self.lock:
            scans = [(p, h, r) for _, p, h, r in self.recent]
        cfg = self.algo_cfg
        points = stitch_scans(scans, odom, voxel=cfg.voxel, max_range=cfg.max_range)
        if len(points) < cfg.min_points:
            return None
        found = self.search.search(points, max_candidates=cfg.max_candidates, min_separation=cfg.min_separation,
                                   min_angle_separation=cfg.min_angle_separation)
        if not found:
            return None
        best = found[0]
        here = float(self.search.score(points, np.array([estimate]))[0])
        near = (math.hypot(best.x - estimate[0], best.y - estimate[1]) < cfg.min_separation
                and abs(float(wrap_angle(best.yaw - estimate[2]))) < cfg.min_angle_separation)
        if near or here > cfg.accept_ratio * best.score or (best.score - here) * len(points) < cfg.min_margin:
            return None
        return (f"({best.x:.2f}, {best.y:.2f}) fits them at {best.score:.2f} against {here:.2f} at the estimate "
                f"({len(points)} readings)")

    # localising ----------------------------------------------------------------------------
    def on_localize(self, _req) -> TriggerResponse:
        ok, message = self.localize()
        return TriggerResponse(success=ok, message=message)

    def localize_when_ready(self) -> None:
        while not rospy.is_shutdown():
            with self.lock:
                ready = self.search is not None and self.last_scan_t is not None
            if ready:
                self.localize()
                return
            rospy.sleep(0.5)

    def localize(self):
        with self.lock:
            if self.session is not None:
                return False, "already localising"
            if self.search is None:
                return False, "no map yet (is map_server running?)"
            self.session = AutoLocalizer(self.map, self.algo_cfg, search=self.search)
            self.session.start(rospy.get_time())
            self.done.clear()
            self.published_searches = 0
        self.cancel_pub.publish(GoalID())                    # stop move_base: we drive now
        rospy.loginfo("auto_localizer: localising (turn, search, legs; at most %.0f s)", self.algo_cfg.timeout)
        while not rospy.is_shutdown() and not self.done.wait(0.2):
            pass
        with self.lock:
            session, self.session = self.session, None
        if session is None or session.status == RUNNING:
            return False, "shut down while localising"
        if session.status == LOCALIZED:
            return True, session.message
        return False, session.message

    def step(self, _event=None) -> None:
        with self.lock:
            session = self.session
        if session is None or self.done.is_set():
            return
        now = rospy.get_time()
        try:
            odom = self.odom_pose()
            self.last_odom_t = now
        except TF_ERRORS as err:
            odom = None
            rospy.logwarn_throttle(5.0, "auto_localizer: no odometry in tf (%s): standing still", err)
        stale = self.last_scan_t is None or now - self.last_scan_t > self.cfg.input_timeout
        if odom is None or stale:
            if stale:
                rospy.logwarn_throttle(5.0, "auto_localizer: no scan for %.1f s: standing still", self.cfg.input_timeout)
            self.cmd_pub.publish(Twist())
            if not session.expire(now):          # the deadline holds without input too
                return
        else:
            session.add_odom(now, odom)
            v, w = session.command(now)
            twist = Twist()
            twist.linear.x, twist.angular.z = v, w
            self.cmd_pub.publish(twist)
        while session.log:
            rospy.loginfo("auto_localizer: %s", session.log.pop(0))
        if session.searches != self.published_searches:
            self.published_searches = session.searches
            self.publish_candidates(session)
        if session.status == LOCALIZED:
            self.cmd_pub.publish(Twist())
            # the place refers to the odometry pose the search started from; the robot has moved
            # since (the last turn command runs on while the search computes: 17-31 deg of turn
            # at 0.4 rad/s in the main job), so hand amcl the place at the latest odometry
            try:
                odom = self.odom_pose()
            except TF_ERRORS as err:
                rospy.logwarn("auto_localizer: no odometry after the search (%s); the place is handed "
                              "to amcl as of the search's start", err)
            self.publish_initial_pose(session, odom)
            self.done.set()
        elif session.status == FAILED:
            self.cmd_pub.publish(Twist())
            rospy.logerr("auto_localizer: %s", session.message)
            self.done.set()

    # outputs -------------------------------------------------------------------------------
    def publish_initial_pose(self, session: AutoLocalizer, odom) -> None:
        x, y, yaw = session.pose_in_map(odom)
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = self.cfg.global_frame
        msg.header.stamp = rospy.Time.now()
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation = yaw_to_quaternion(yaw)
        cov = np.zeros((6, 6))
        c = np.asarray(session.covariance, dtype=float)
        cov[np.ix_([0, 1, 5], [0, 1, 5])] = c
        cov[0, 0] = max(cov[0, 0], self.cfg.min_xy_std ** 2)
        cov[1, 1] = max(cov[1, 1], self.cfg.min_xy_std ** 2)
        cov[5, 5] = max(cov[5, 5], self.cfg.min_yaw_std ** 2)
        msg.pose.covariance = cov.ravel().tolist()
        self.pose_pub.publish(msg)
        with self.lock:
            if self.monitor is not None:
                self.monitor.reset()
        rospy.loginfo("auto_localizer: localised at (%.2f, %.2f, %.0f deg): %s", x, y, math.degrees(yaw),
                      session.message)

    def publish_candidates(self, session: AutoLocalizer) -> None:
        stamp = rospy.Time.now()
        poses = PoseArray()
        poses.header.frame_id, poses.header.stamp = self.cfg.global_frame, stamp
        markers = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        markers.markers.append(clear)
        best = session.candidates[0].score if session.candidates else 1.0
        for i, c in enumerate(session.candidates):
            p = Pose()
            p.position.x, p.position.y = c.x, c.y
            p.orientation = yaw_to_quaternion(c.yaw)
            poses.poses.append(p)
            for kind in (Marker.ARROW, Marker.TEXT_VIEW_FACING):
                m = Marker()
                m.header = poses.header
                m.ns = "candidates" if kind == Marker.ARROW else "scores"
                m.id, m.type, m.action = i, kind, Marker.ADD
                m.pose = Pose()
                m.pose.position.x, m.pose.position.y = c.x, c.y
                m.pose.orientation = p.orientation
                share = c.score / best if best > 0 else 0.0
                m.color.r, m.color.g, m.color.b, m.color.a = 1.0 - share, share, 0.2, 1.0
                if kind == Marker.ARROW:
                    m.scale.x, m.scale.y, m.scale.z = 0.5, 0.08, 0.08
                else:
                    m.pose.position.z = 0.4
                    m.scale.z = 0.25
                    m.text = f"#{i + 1} {c.score:.2f}"
                markers.markers.append(m)
        self.cand_pub.publish(poses)
        self.marker_pub.publish(markers)


def main() -> None:
    rospy.init_node("auto_localizer")
    AutoLocalizerNode()
    rospy.spin()
