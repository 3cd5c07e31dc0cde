"""``scripted_rpm``: plays a scripted sequence of wheel speeds on ``rpm`` as the firmware would,
and logs the ``odom`` pose against the exact-arc pose expected at the end of each segment.

The main job uses it (until the simulated robot exists) to show odometry responding to a
wheel-speed input. Private parameters: ``~segments`` (list of [left rpm, right rpm, seconds]),
``~rate`` (message rate [Hz], default 10), ``~start_delay`` [s].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List

import rospy
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry

from ..conversions import quaternion_to_yaw
from ..kinematics import DiffDriveGeometry, integrate_wheels, rpm_to_speed, speed_to_rpm
from ..params import check_ranges, param_error, ranged
from . import load_config

_GEOMETRY = DiffDriveGeometry()
_SIDE_RPM = speed_to_rpm(0.2)                                  # 0.2 m/s forward
_SPIN_RPM = speed_to_rpm(0.5 * 0.5 * _GEOMETRY.track_width)    # 0.5 rad/s in place
# a 1 m square driven counter-clockwise: forward 5 s, quarter turn (pi/2 / 0.5 rad/s) in place
DEFAULT_SEGMENTS = [[_SIDE_RPM, _SIDE_RPM, 5.0], [-_SPIN_RPM, _SPIN_RPM, math.pi]] * 4


@dataclass(frozen=True)
class ScriptedRpmConfig:
    """Private parameters of scripted_rpm."""

    segments: List[List[float]] = field(default_factory=lambda: [list(s) for s in DEFAULT_SEGMENTS])
    rate: float = ranged(10.0, gt=0)    # message rate [Hz]
    start_delay: float = 1.0            # [s] before the first message (<= 0: none)

    def __post_init__(self) -> None:
        check_ranges(self)
        if not (isinstance(self.segments, (list, tuple)) and all(
                isinstance(s, (list, tuple)) and len(s) == 3 and
                all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in s)
                for s in self.segments)):
            raise param_error("segments", "a list of [left rpm, right rpm, seconds]", self.segments)


def main() -> None:
    rospy.init_node("scripted_rpm")
    config = load_config(ScriptedRpmConfig, "scripted_rpm")
    segments, rate = config.segments, config.rate
    rospy.sleep(config.start_delay)
    pub = rospy.Publisher("rpm", Vector3Stamped, queue_size=50)
    latest = {}
    rospy.Subscriber("odom", Odometry, lambda m: latest.update(odom=m), queue_size=1)
    while pub.get_num_connections() == 0 and not rospy.is_shutdown():
        rospy.sleep(0.1)
    x = y = yaw = 0.0
    period = 1.0 / rate
    for index, (rpm_left, rpm_right, duration) in enumerate(segments):
        steps = int(math.floor(duration / period + 1e-9))
        dts = [period] * steps + ([duration - steps * period] if duration - steps * period > 1e-9 else [])
        for dt in dts:
            if rospy.is_shutdown():
                return
            msg = Vector3Stamped()
            msg.header.stamp = rospy.Time.now()
            msg.vector.x, msg.vector.y, msg.vector.z = rpm_left, rpm_right, dt
            pub.publish(msg)
            x, y, yaw = integrate_wheels(x, y, yaw, rpm_to_speed(rpm_left) * dt,
                                         rpm_to_speed(rpm_right) * dt, _GEOMETRY.track_width)
            rospy.sleep(dt)
        rospy.sleep(0.3)  # let base_controller publish the end of the segment
        odom = latest.get("odom")
        if odom is None:
            rospy.logwarn("scripted_rpm: segment %d done, no odom received yet", index + 1)
            continue
        p = odom.pose.pose
        rospy.loginfo("scripted_rpm: segment %d/%d (L %.1f rpm, R %.1f rpm, %.2f s): odom x=%.3f y=%.3f "
                      "yaw=%.1f deg | expected x=%.3f y=%.3f yaw=%.1f deg", index + 1, len(segments),
                      rpm_left, rpm_right, duration, p.position.x, p.position.y,
                      math.degrees(quaternion_to_yaw(p.orientation)), x, y, math.degrees(yaw))
    rospy.loginfo("scripted_rpm: script finished")
