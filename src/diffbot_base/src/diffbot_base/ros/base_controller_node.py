"""ROS adapter for :mod:`diffbot_base.odometry`: the thesis's ``base_controller`` node.

Subscribes ``rpm`` (geometry_msgs/Vector3Stamped: x left rpm, y right rpm, z loop dt [s]) and
``gyro`` (geometry_msgs/Vector3, z yaw rate [rad/s]); publishes ``odom`` (nav_msgs/Odometry) at
``~publish_rate`` and, with ``~publish_tf``, the transform ``odom_frame -> base_frame``.
"""
from __future__ import annotations

import threading

import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped, Vector3, Vector3Stamped
from nav_msgs.msg import Odometry

from ..conversions import diagonal_covariance, yaw_to_quaternion
from ..odometry import InvalidInput, OdometryConfig, WheelOdometry
from . import load_config


class BaseControllerNode:
    def __init__(self) -> None:
        self.config = config = load_config(OdometryConfig, "base_controller")
        self.odometry = WheelOdometry(config)
        self.lock = threading.Lock()
        self.last_stamp = rospy.Time(0)       # stamp of the newest accepted rpm message
        self.published_stamp = rospy.Time(0)  # stamp of the last odom published
        self.odom_pub = rospy.Publisher("odom", Odometry, queue_size=50)
        self.diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self.slipping = False
        self.tf_broadcaster = tf2_ros.TransformBroadcaster() if config.publish_tf else None
        rospy.Subscriber("rpm", Vector3Stamped, self.on_rpm, queue_size=50)
        rospy.Subscriber("gyro", Vector3, self.on_gyro, queue_size=50)
        self.timer = rospy.Timer(rospy.Duration(1.0 / config.publish_rate), self.publish, reset=True)
        self.diag_timer = rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics, reset=True)

    def on_rpm(self, msg: Vector3Stamped) -> None:
        now = rospy.Time.now()
        with self.lock:
            try:
                self.odometry.update(msg.vector.x, msg.vector.y, msg.vector.z, now.to_sec())
            except InvalidInput as err:
                rospy.logwarn_throttle(2.0, "base_controller: rpm: %s", err)
                return
            self.last_stamp = msg.header.stamp if not msg.header.stamp.is_zero() else now
            slipping = self.odometry.state.slipping
            slip_rate = self.odometry.state.slip_rate
        if self.config.use_imu and not self.odometry.gyro_fresh(now.to_sec()):
            rospy.logwarn_throttle(5.0, "base_controller: use_imu is set but no gyro for %.1f s; "
                                   "heading from the wheels alone", self.config.gyro_timeout)
        if slipping != self.slipping:
            self.slipping = slipping
            if slipping:
                rospy.logwarn("base_controller: wheel slip: wheels and gyro disagree by %.2f rad/s; "
                              "odometry covariance inflated", slip_rate)
            else:
                rospy.loginfo("base_controller: wheels and gyro agree again")
            self.publish_diagnostics()

    def on_gyro(self, msg: Vector3) -> None:
        try:
            with self.lock:
                self.odometry.set_gyro(msg.z, rospy.Time.now().to_sec())
        except InvalidInput as err:
            rospy.logwarn_throttle(2.0, "base_controller: gyro: %s", err)

    def publish_diagnostics(self, _event=None) -> None:
        with self.lock:
            state = self.odometry.state
            bias = self.odometry.gyro_bias
            now = rospy.Time.now()
            stale = self.odometry.is_stale(now.to_sec())
        status = DiagnosticStatus(name="base_controller: odometry", hardware_id="diffbot_base")
        if state.slipping:
            status.level, status.message = DiagnosticStatus.WARN, "wheel slip"
        elif stale:
            status.level, status.message = DiagnosticStatus.WARN, "no rpm from the base"
        else:
            status.level, status.message = DiagnosticStatus.OK, "ok"
        status.values = [KeyValue("slip_rate", "%.3f" % state.slip_rate), KeyValue("gyro_bias", "%.4f" % bias),
                         KeyValue("use_imu", str(self.config.use_imu))]
        array = DiagnosticArray()
        array.header.stamp = now
        array.status = [status]
        self.diag_pub.publish(array)

    def publish(self, _event=None) -> None:
        now = rospy.Time.now()
        if now + rospy.Duration(1.0) < self.published_stamp:
            rospy.logwarn("base_controller: time jumped back by %.1f s (bag loop or sim reset); "
                          "restarting the stamps", (self.published_stamp - now).to_sec())
            self.published_stamp = self.last_stamp = rospy.Time(0)
            self.odometry.last_update_time = None
        with self.lock:
            state = self.odometry.state
            stale = self.odometry.is_stale(now.to_sec())
            v, omega = self.odometry.twist(now.to_sec())
            covariance = diagonal_covariance(self.odometry.covariance_diagonal())
            x, y, yaw = state.x, state.y, state.yaw
            # a fresh measurement is stamped with its own time. Without one the pose is held at 'now'
            # only once the input is stale (the wheels are taken as stopped) or the wheels were at
            # rest: a moving robot whose next rpm is merely late is somewhere else by now, and
            # the held pose at a later stamp would make tf stop and jump (up to one loop of motion)
            fresh = self.last_stamp > self.published_stamp
            moving = state.moving
            stamp = self.last_stamp if fresh else now
        if not fresh and moving and not stale:
            return
        if stale and self.odometry.last_update_time is not None:
            rospy.logwarn_throttle(5.0, "base_controller: no valid rpm for more than %.2f s; "
                                   "publishing zero twist", self.config.rpm_timeout)
        if stamp <= self.published_stamp:
            return  # clock did not advance (sim time paused): nothing new to say
        self.published_stamp = stamp
        quaternion = yaw_to_quaternion(yaw)

        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = self.config.odom_frame
        odom.child_frame_id = self.config.base_frame
        odom.pose.pose.position.x = x
        odom.pose.pose.position.y = y
        odom.pose.pose.orientation = quaternion
        odom.pose.covariance = covariance
        odom.twist.twist.linear.x = v
        odom.twist.twist.angular.z = omega
        odom.twist.covariance = covariance
        self.odom_pub.publish(odom)

        if self.tf_broadcaster is not None:
            t = TransformStamped()
            t.header = odom.header
            t.child_frame_id = self.config.base_frame
            t.transform.translation.x = x
            t.transform.translation.y = y
            t.transform.rotation = quaternion
            self.tf_broadcaster.sendTransform(t)


def main() -> None:
    rospy.init_node("base_controller")
    BaseControllerNode()
    rospy.spin()
