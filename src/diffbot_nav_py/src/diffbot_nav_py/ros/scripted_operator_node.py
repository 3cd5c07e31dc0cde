"""ROS adapter for :class:`diffbot_nav_py.teleop.WaypointTour`: ``scripted_operator``, a
stand-in for the joystick operator in headless runs. Follows the pose on ``pose`` (nav_msgs/
Odometry; sim.launch users remap it to base_pose_ground_truth, as an operator watching the
robot would, or to odom) through ``~waypoints`` and publishes ``cmd_vel`` at ``~rate``. No pose
for ``~pose_timeout`` -> zero cmd_vel. At the end: zero cmd_vel, ``~done`` (std_msgs/Bool,
latched) true, and with ``~exit_when_done`` the node exits (``required="true"`` ends a launch).
"""
from __future__ import annotations

import threading

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from diffbot_base.conversions import quaternion_to_yaw
from diffbot_base.ros import load_config

from ..teleop import OperatorConfig, WaypointTour


class ScriptedOperatorNode:
    def __init__(self) -> None:
        self.config = load_config(OperatorConfig, "scripted_operator")
        self.tour = WaypointTour(self.config)
        self.lock = threading.Lock()
        self.pose = None
        self.pose_time = None
        self.pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.done_pub = rospy.Publisher("~done", Bool, queue_size=1, latch=True)
        self.done_pub.publish(Bool(data=False))
        rospy.Subscriber("pose", Odometry, self.on_pose, queue_size=1)
        rospy.loginfo("scripted_operator: tour of %d waypoints: %s", len(self.config.waypoints),
                      self.config.waypoints)
        self.index = -1
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.config.rate), self.on_timer, reset=True)

    def on_pose(self, msg: Odometry) -> None:
        p = msg.pose.pose
        with self.lock:
            self.pose = (p.position.x, p.position.y, quaternion_to_yaw(p.orientation))
            self.pose_time = rospy.Time.now()

    def on_timer(self, _event) -> None:
        with self.lock:
            pose, stamp = self.pose, self.pose_time
        if pose is None or (rospy.Time.now() - stamp).to_sec() > self.config.pose_timeout:
            rospy.logwarn_throttle(5.0, "scripted_operator: no pose on %s; holding still",
                                   rospy.resolve_name("pose"))
            self.pub.publish(Twist())
            return
        v, omega = self.tour.command(*pose)
        if self.tour.index != self.index and not self.tour.done:
            self.index = self.tour.index
            rospy.loginfo("scripted_operator: heading for waypoint %d %s", self.index,
                          self.tour.target)
        out = Twist()
        out.linear.x, out.angular.z = v, omega
        self.pub.publish(out)
        if self.tour.done:
            rospy.loginfo("scripted_operator: tour complete at (%.2f, %.2f)", pose[0], pose[1])
            self.done_pub.publish(Bool(data=True))
            self.timer.shutdown()
            if self.config.exit_when_done:
                rospy.sleep(0.5)
                rospy.signal_shutdown("tour complete")


def main() -> None:
    rospy.init_node("scripted_operator")
    ScriptedOperatorNode()
    rospy.spin()
