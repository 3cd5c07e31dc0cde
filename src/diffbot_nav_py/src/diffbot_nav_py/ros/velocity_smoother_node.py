"""``velocity_smoother``: limits velocity, acceleration and jerk (see safety/velocity_smoother.py).

Sub ``cmd_vel_in`` (geometry_msgs/Twist), pub ``cmd_vel_out`` at ``~smoothing_frequency`` while the
robot is commanded or still moving (then one final zero). Parameters: the fields of
VelocitySmootherConfig as [linear, angular] pairs.
"""
from __future__ import annotations

import threading

import rospy
from geometry_msgs.msg import Twist

from diffbot_base.ros import load_config

from ..safety.velocity_smoother import VelocitySmoother, VelocitySmootherConfig


class VelocitySmootherNode:
    def __init__(self) -> None:
        config = load_config(VelocitySmootherConfig, "velocity_smoother")
        self.smoother = VelocitySmoother(config)
        self.lock = threading.Lock()
        self.last_step = None
        self.resting = True
        self.pub = rospy.Publisher("cmd_vel_out", Twist, queue_size=1)
        rospy.Subscriber("cmd_vel_in", Twist, self.on_cmd, queue_size=1)
        rospy.Timer(rospy.Duration(1.0 / config.smoothing_frequency), self.step, reset=True)

    def on_cmd(self, msg: Twist) -> None:
        with self.lock:
            self.smoother.set_target(msg.linear.x, msg.angular.z, rospy.Time.now().to_sec())
            self.resting = False

    def step(self, _event=None) -> None:
        now = rospy.Time.now().to_sec()
        with self.lock:
            if self.last_step is not None and now < self.last_step:
                rospy.logwarn("velocity_smoother: time jumped back; stopping and starting over")
                self.smoother.reset()          # bag loop or simulator reset
                self.smoother.last_command_time = None
            dt = 0.0 if self.last_step is None or now < self.last_step else now - self.last_step
            self.last_step = now
            if self.resting:
                return
            v, omega = self.smoother.step(dt, now)
            if v == 0.0 and omega == 0.0 and self.smoother.timed_out(now):
                self.resting = True            # publish this zero, then stay quiet
        msg = Twist()
        msg.linear.x, msg.angular.z = v, omega
        self.pub.publish(msg)


def main() -> None:
    rospy.init_node("velocity_smoother")
    VelocitySmootherNode()
    rospy.spin()
