"""``collision_monitor``: checks every command against the latest raw scan (see safety/collision_monitor.py).

Sub ``cmd_vel_in`` (geometry_msgs/Twist) and ``scan`` (sensor_msgs/LaserScan); pub ``cmd_vel_out``
(the command that is safe to send), ``~state`` (std_msgs/String, latched: free, slowdown, approach,
stop, no_data, blind_reverse) and the zones ``~polygon_stop`` and ``~polygon_slowdown`` (geometry_msgs/PolygonStamped
in ``~base_frame_id``) for RViz. Parameters: the fields of CollisionMonitorConfig (``~footprint`` as
a list or as costmap_2d's string form).
"""
from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point32, PolygonStamped, Twist
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

from diffbot_base.geometry import strip_frame
from diffbot_base.ros import load_config
from diffbot_base.ros.tf import TF_ERRORS, lookup_pose2d, transform_to_matrix, transform_to_pose2d

from ..safety.collision_monitor import (BLIND_REVERSE, NO_DATA, STOP, CollisionMonitor, CollisionMonitorConfig,
                                       scan_time)


class CollisionMonitorNode:
    def __init__(self) -> None:
        self.config = config = load_config(CollisionMonitorConfig, "collision_monitor")
        self.monitor = CollisionMonitor(config)
        self.lock = threading.Lock()
        self.last_cmd = None          # (v, omega, receipt time)
        self.last_out = (0.0, 0.0)
        self.state = None
        self.remembering = False
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.cmd_pub = rospy.Publisher("cmd_vel_out", Twist, queue_size=1)
        self.state_pub = rospy.Publisher("~state", String, queue_size=1, latch=True)
        self.zone_pubs = {name: rospy.Publisher("~polygon_" + name, PolygonStamped, queue_size=1, latch=True)
                          for name in ("stop", "slowdown")}
        rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=1)
        rospy.Subscriber("cmd_vel_in", Twist, self.on_cmd, queue_size=1)
        rospy.Timer(rospy.Duration(1.0), self.publish_zones, reset=True)
        self.publish_zones()
        self.set_state(NO_DATA)

    def on_scan(self, scan: LaserScan) -> None:
        frame = strip_frame(scan.header.frame_id)
        cfg = self.config
        try:
            t = self.tf_buffer.lookup_transform(cfg.base_frame_id, frame, rospy.Time(0),
                                                rospy.Duration(cfg.transform_tolerance))
        except TF_ERRORS as err:
            rospy.logwarn_throttle(2.0, "collision_monitor: no transform %s -> %s (%s); scan ignored",
                                   frame, cfg.base_frame_id, err)
            return
        base_in_odom = self.odom_pose(scan.header.stamp) if cfg.near_memory_range > 0 else None
        now = rospy.Time.now().to_sec()
        measured = scan_time(scan.header.stamp.to_sec(), now)
        if now - measured > cfg.source_timeout:
            rospy.logwarn_throttle(2.0, "collision_monitor: the scan arrived %.2f s after it was taken (more than "
                                   "source_timeout %.2f s): stale, the robot stops", now - measured,
                                   cfg.source_timeout)
        with self.lock:
            result = self.monitor.update_scan(np.asarray(scan.ranges), scan.angle_min, scan.angle_increment,
                                              scan.range_min, scan.range_max, transform_to_matrix(t),
                                              base_in_odom, measured)
            if not result.accepted:
                rospy.logwarn_throttle(2.0, "collision_monitor: blind scan: %d of %d beams are NaN (more than "
                                       "max_nan_fraction %.2f); not trusted, the robot stops after "
                                       "source_timeout %.2f s without a valid scan", round(result.nan_fraction *
                                       len(scan.ranges)), len(scan.ranges), cfg.max_nan_fraction,
                                       cfg.source_timeout)
                return
            if result.remembered and not self.remembering:
                rospy.loginfo("collision_monitor: %d near point(s) the scan no longer sees (closer than its "
                              "range_min or out of view) are kept from earlier scans", result.remembered)
            self.remembering = result.remembered > 0
            recent = self.last_cmd is not None and now - self.last_cmd[2] <= cfg.cmd_vel_timeout
            if recent:
                # a command already passed may have become unsafe: correct it at once
                self.evaluate(self.last_cmd[0], self.last_cmd[1], now, only_if_changed=True)

    def odom_pose(self, stamp: rospy.Time):
        """(x, y, yaw) of the base in the odometry frame at ``stamp`` (the latest if that does not
        come within 0.05 s: odometry may come at only 10 Hz), None without that transform (the
        near memory is then dropped). Never waits when there is no odometry frame at all."""
        cfg = self.config
        try:
            latest = self.tf_buffer.lookup_transform(cfg.odom_frame_id, cfg.base_frame_id, rospy.Time(0))
        except TF_ERRORS as err:
            rospy.logwarn_throttle(5.0, "collision_monitor: no transform %s -> %s (%s); near memory off",
                                   cfg.odom_frame_id, cfg.base_frame_id, err)
            return None
        wait = 0.0 if latest.header.stamp >= stamp else 0.05
        try:
            return lookup_pose2d(self.tf_buffer, cfg.odom_frame_id, cfg.base_frame_id, stamp, wait)
        except TF_ERRORS:
            return transform_to_pose2d(latest)

    def on_cmd(self, cmd: Twist) -> None:
        now = rospy.Time.now().to_sec()
        with self.lock:
            self.last_cmd = (cmd.linear.x, cmd.angular.z, now)
            self.evaluate(cmd.linear.x, cmd.angular.z, now)

    def evaluate(self, v: float, omega: float, now: float, only_if_changed: bool = False) -> None:
        verdict = self.monitor.check(v, omega, now)
        self.set_state(verdict.state)
        out = (verdict.v, verdict.omega)
        if only_if_changed and np.allclose(out, self.last_out):
            return
        self.last_out = out
        msg = Twist()
        msg.linear.x, msg.angular.z = out
        self.cmd_pub.publish(msg)

    def set_state(self, state: str) -> None:
        if state == self.state:
            return
        if state in (STOP, NO_DATA, BLIND_REVERSE):
            why = {NO_DATA: "no recent valid scan", STOP: "obstacle in the stop zone or contact imminent",
                   BLIND_REVERSE: "backing up onto floor the scan has not seen free: only the turn is sent"}
            rospy.logwarn("collision_monitor: %s (%s)", state.upper(), why[state])
        else:
            rospy.loginfo("collision_monitor: %s", state)
        self.state = state
        self.state_pub.publish(String(state))

    def publish_zones(self, _event=None) -> None:
        for name, zone in (("stop", self.monitor.stop_zone), ("slowdown", self.monitor.slowdown_zone)):
            msg = PolygonStamped()
            msg.header.frame_id = self.config.base_frame_id
            msg.header.stamp = rospy.Time.now()
            msg.polygon.points = [Point32(float(x), float(y), 0.0) for x, y in zone]
            self.zone_pubs[name].publish(msg)


def main() -> None:
    rospy.init_node("collision_monitor")
    CollisionMonitorNode()
    rospy.spin()
