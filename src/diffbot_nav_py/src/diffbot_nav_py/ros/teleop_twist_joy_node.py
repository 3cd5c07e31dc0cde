"""ROS adapter for :func:`diffbot_nav_py.teleop.joy_to_twist`: ``teleop_twist_joy``, like
upstream teleop_twist_joy's teleop_node: subscribes ``joy``, publishes ``cmd_vel`` while the
dead-man ``~enable_button`` (or turbo) is held, and one zero Twist when it is released. Extra:
``~joy_timeout`` > 0 also sends a zero Twist when ``joy`` goes silent while driving.
"""
from __future__ import annotations

import threading

import rospy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Joy

from diffbot_base.ros import load_config

from ..teleop import JoyTeleopConfig, joy_to_twist


class TeleopTwistJoyNode:
    def __init__(self) -> None:
        self.config = load_config(JoyTeleopConfig, "teleop_twist_joy")
        self.lock = threading.Lock()
        self.sent_no_motion = True
        self.last_joy = rospy.Time.now()
        self.pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        rospy.Subscriber("joy", Joy, self.on_joy, queue_size=1)
        if self.config.joy_timeout > 0:
            rospy.Timer(rospy.Duration(0.5 * self.config.joy_timeout), self.on_timer, reset=True)

    def stop(self) -> None:
        self.pub.publish(Twist())
        self.sent_no_motion = True

    def on_joy(self, msg: Joy) -> None:
        twist = joy_to_twist(msg.axes, msg.buttons, self.config)
        with self.lock:
            self.last_joy = rospy.Time.now()
            if twist is None:
                if not self.sent_no_motion:
                    self.stop()
                return
            out = Twist()
            out.linear.x, out.linear.y, out.linear.z, out.angular.z = twist
            self.pub.publish(out)
            self.sent_no_motion = False

    def on_timer(self, _event) -> None:
        with self.lock:
            silent = (rospy.Time.now() - self.last_joy).to_sec() > self.config.joy_timeout
            if silent and not self.sent_no_motion:
                rospy.logwarn("teleop_twist_joy: no joy for %.2f s; stopping the robot",
                              self.config.joy_timeout)
                self.stop()


def main() -> None:
    rospy.init_node("teleop_twist_joy")
    TeleopTwistJoyNode()
    rospy.spin()
