"""ROS adapter for :class:`diffbot_nav_py.teleop.KeyboardTeleop`: ``teleop_twist_keyboard``.

Like upstream teleop_twist_keyboard: reads single keys from the terminal (raw mode, restored on
exit), publishes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``~stamped``) from a
publisher thread (on change, or at ``~repeat_rate``); a key timeout (``~key_timeout``) stops the
robot, so holding a key (terminal key repeat) drives and letting go stops; CTRL-C quits, and a
zero Twist is sent on exit.
"""
from __future__ import annotations

import select
import sys
import termios
import threading
import tty

import rospy
from geometry_msgs.msg import Twist, TwistStamped

from diffbot_base.ros import load_config

from ..teleop import KEYBOARD_HELP, ZERO, KeyboardConfig, KeyboardTeleop


def to_msg(twist, config: KeyboardConfig):
    msg = TwistStamped() if config.stamped else Twist()
    t = msg.twist if config.stamped else msg
    t.linear.x, t.linear.y, t.linear.z, t.angular.z = twist
    if config.stamped:
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = config.frame_id
    return msg


class Publisher(threading.Thread):
    """Publishes the newest twist on change, or every 1/repeat_rate s."""

    def __init__(self, config: KeyboardConfig) -> None:
        super().__init__(daemon=True)
        self.config = config
        self.pub = rospy.Publisher("cmd_vel", TwistStamped if config.stamped else Twist, queue_size=1)
        self.condition = threading.Condition()
        self.twist = ZERO
        self.fresh = False
        self.running = True

    def wait_for_subscribers(self) -> None:
        i = 0
        while not rospy.is_shutdown() and self.pub.get_num_connections() == 0:
            if i == 4:
                rospy.loginfo("teleop_twist_keyboard: waiting for a subscriber on %s",
                              self.pub.resolved_name)
            rospy.sleep(0.5)
            i = (i + 1) % 5

    def update(self, twist) -> None:
        with self.condition:
            self.twist, self.fresh = twist, True
            self.condition.notify()

    def stop(self) -> None:
        with self.condition:
            self.running = False
            self.condition.notify()
        self.join(2.0)

    def run(self) -> None:
        timeout = 1.0 / self.config.repeat_rate if self.config.repeat_rate > 0 else None
        while True:
            with self.condition:
                if self.running and not self.fresh:
                    self.condition.wait(timeout)
                if not self.running:
                    break
                twist, self.fresh = self.twist, False
            self.pub.publish(to_msg(twist, self.config))
        self.pub.publish(to_msg(ZERO, self.config))      # stop the robot on exit


def read_key(settings, timeout):
    tty.setraw(sys.stdin.fileno())
    ready, _, _ = select.select([sys.stdin], [], [], timeout)
    key = sys.stdin.read(1) if ready else ""
    termios.tcsetattr(sys.stdin, termios.TCSADRAIN, settings)
    return key


def main() -> None:
    rospy.init_node("teleop_twist_keyboard")
    config = load_config(KeyboardConfig, "teleop_twist_keyboard")
    if not sys.stdin.isatty():
        rospy.logfatal("teleop_twist_keyboard: stdin is not a terminal; run it with rosrun "
                       "in a terminal (or launch-prefix=\"xterm -e\")")
        raise SystemExit(2)
    settings = termios.tcgetattr(sys.stdin)
    teleop = KeyboardTeleop(config)
    publisher = Publisher(config)
    publisher.start()
    timeout = config.key_timeout if config.key_timeout > 0 else None
    try:
        publisher.wait_for_subscribers()
        sys.stdout.write(KEYBOARD_HELP)
        sys.stdout.write("currently:\tspeed %s\tturn %s\r\n" % (teleop.speed, teleop.turn))
        while not rospy.is_shutdown():
            key = read_key(settings, timeout)
            if key == "\x03":
                break
            twist = teleop.key(key)
            if twist is None:
                continue
            if key in "qzwxec" and key:
                sys.stdout.write("currently:\tspeed %.3f\tturn %.3f\r\n" % (teleop.speed, teleop.turn))
            publisher.update(twist)
    finally:
        publisher.stop()
        termios.tcsetattr(sys.stdin, termios.TCSADRAIN, settings)
