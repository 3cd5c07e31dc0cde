"""ROS adapter for :class:`diffbot_nav_py.teleop.JoystickState`: ``joy_node``, like the joy
package's: reads the Linux joystick device ``~dev`` and publishes ``joy`` (sensor_msgs/Joy) on
every change (events closer than ``~coalesce_interval`` merged) and, with ``~autorepeat_rate``,
also while idle. A missing or unplugged device is reported and retried every second; on loss
all axes and buttons are published as released, so a teleop dead-man lets go.
"""
from __future__ import annotations

import os
import select

import rospy
from sensor_msgs.msg import Joy

from diffbot_base.ros import load_config

from ..teleop import JoyConfig, JoystickState


class JoyNode:
    def __init__(self) -> None:
        self.config = load_config(JoyConfig, "joy_node")
        self.pub = rospy.Publisher("joy", Joy, queue_size=1)

    def publish(self, state: JoystickState) -> None:
        msg = Joy()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = self.config.dev
        msg.axes = list(state.axes)
        msg.buttons = list(state.buttons)
        self.pub.publish(msg)

    def run(self) -> None:
        cfg = self.config
        while not rospy.is_shutdown():
            try:
                fd = os.open(cfg.dev, os.O_RDONLY | os.O_NONBLOCK)
            except OSError as err:
                rospy.logerr_throttle(10.0, "joy_node: couldn't open joystick %s (%s). Will retry "
                                      "every second.", cfg.dev, err.strerror)
                rospy.sleep(1.0)
                continue
            rospy.loginfo("joy_node: opened joystick %s; deadzone %.3f", cfg.dev, cfg.deadzone)
            state = JoystickState(cfg.deadzone)
            try:
                self.read_loop(fd, state)
            except OSError as err:
                rospy.logerr("joy_node: joystick %s lost (%s); releasing everything and retrying",
                             cfg.dev, err.strerror)
                state.axes = [0.0] * len(state.axes)
                state.buttons = [0] * len(state.buttons)
                self.publish(state)
            finally:
                os.close(fd)

    def read_loop(self, fd: int, state: JoystickState) -> None:
        cfg = self.config
        pending = b""
        idle = 1.0 / cfg.autorepeat_rate if cfg.autorepeat_rate > 0 else 1.0
        while not rospy.is_shutdown():
            ready, _, _ = select.select([fd], [], [], idle)
            if ready:
                chunk = os.read(fd, 4096)
                if not chunk:
                    raise OSError(19, "device gone")
                pending += chunk
                # coalesce: gather events arriving within coalesce_interval
                while select.select([fd], [], [], cfg.coalesce_interval)[0]:
                    more = os.read(fd, 4096)
                    if not more:
                        break
                    pending += more
                pending = pending[state.feed(pending):]
                self.publish(state)
            elif cfg.autorepeat_rate > 0 and (state.axes or state.buttons):
                self.publish(state)


def main() -> None:
    rospy.init_node("joy_node")
    JoyNode().run()
