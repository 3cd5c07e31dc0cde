#!/usr/bin/python3
"""Unknown obstacles, move_base alone (issue 18 item 4, the CI slice of bench/obstacle_battery.py).

navigation.launch without the safety layer (move_base's cmd_vel drives the base), the Kinect, the
project's config/*.yaml. Once the robot drives straight towards its goal, an obstacle unknown to
the map appears on its way:

~scenario: ``box`` — a box of side ~size (0.4 m), its near face ~ahead m (1.0) in front of the
  footprint's front; ``person`` — a person (cylinder r 0.2 m) who crosses the robot's way
  ~ahead m in front of it at 0.6 m/s, from 1.2 m beside it.
The robot must reach ~goal_x, ~goal_y without contact (sim/collision, ground truth). Prints the
closest approach (footprint edge to the obstacle's edge, ground truth).
"""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from visualization_msgs.msg import Marker

from diffbot_base.geometry import relative, transform_points
from diffbot_nav_py.safety.collision_monitor import distance_to_polygon
from faults_nav import FOOTPRINT, NavProbe, alive


def marker(kind, x, y, yaw, size, action=Marker.ADD):
    m = Marker()
    m.header.frame_id = "map"
    m.header.stamp = rospy.Time.now()
    m.ns, m.id = "battery", 0
    m.type = Marker.CUBE if kind == "box" else Marker.CYLINDER
    m.action = action
    m.pose.position.x, m.pose.position.y = x, y
    m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    m.scale.x = m.scale.y = size
    m.scale.z = 1.0 if kind == "box" else 1.7
    return m


def edge_points(kind, x, y, yaw, size):
    """Points on the obstacle's outline (world), every 2 cm."""
    if kind == "box":
        u = np.linspace(-0.5, 0.5, 21) * size
        h = 0.5 * size
        local = np.concatenate([np.column_stack([u, np.full(21, h)]), np.column_stack([u, np.full(21, -h)]),
                                np.column_stack([np.full(21, h), u]), np.column_stack([np.full(21, -h), u])])
    else:
        a = np.linspace(0, 2 * math.pi, 64, endpoint=False)
        local = 0.5 * size * np.column_stack([np.cos(a), np.sin(a)])
    return transform_points(local, (x, y, yaw))


class ObstacleBattery(unittest.TestCase):
    def test_unknown_obstacle_without_the_safety_layer(self):
        probe = NavProbe("obstacle_battery_test", clock="wall")
        scenario = rospy.get_param("~scenario", "box")
        size = float(rospy.get_param("~size", 0.4))
        ahead = float(rospy.get_param("~ahead", 1.0))
        goal = (float(rospy.get_param("~goal_x", 3.0)), float(rospy.get_param("~goal_y", 0.0)))
        kind = "box" if scenario == "box" else "cylinder"
        if kind == "cylinder":
            size = 0.4
        pub = rospy.Publisher("sim/obstacle", Marker, queue_size=5, latch=True)
        probe.wait_ready(self)
        t0 = time.time()
        probe.send_goal(*goal)
        self.assertTrue(probe.wait_for(lambda: probe.moved_since(t0) > 0.15 and probe.pose()[3] > 0.1
                                       and abs(probe.pose()[4]) < 0.1, 120.0), "the robot never drove straight")
        x, y, yaw = probe.pose()[:3]
        d = FOOTPRINT[2][0] + ahead + 0.5 * size
        ox, oy = x + d * math.cos(yaw), y + d * math.sin(yaw)
        where = {"x": ox, "y": oy}
        if scenario == "person":
            side = 1.0
            heading = yaw - side * math.pi / 2          # walks from the robot's left to its right
            start = (ox - 1.2 * math.cos(heading), oy - 1.2 * math.sin(heading))
            where.update(x=start[0], y=start[1])
        pub.publish(marker(kind, where["x"], where["y"], yaw, size))
        probe.say("%s (%.2f m) placed at (%.2f, %.2f), the robot at (%.2f, %.2f, %.0f deg)", scenario, size,
                  where["x"], where["y"], x, y, math.degrees(yaw))
        gaps = []
        done = threading.Event()

        def watch():
            fp = np.array(FOOTPRINT)
            t_start = time.time()
            while not done.is_set():
                if scenario == "person":
                    s = min(0.6 * (time.time() - t_start) / 1.0, 2.8)   # wall time: 0.6 m/s at rtf 1
                    s *= float(rospy.get_param("/sim_world/real_time_factor", 1.0))
                    s = min(s, 2.8)
                    where.update(x=start[0] + s * math.cos(heading), y=start[1] + s * math.sin(heading))
                    pub.publish(marker(kind, where["x"], where["y"], yaw, size))
                px, py, pyaw = probe.pose()[:3]
                pts = edge_points(kind, where["x"], where["y"], yaw, size)
                local = np.array([relative((px, py, pyaw), (qx, qy, 0.0))[:2] for qx, qy in pts])
                gaps.append(float(distance_to_polygon(local, fp).min()))
                time.sleep(0.05)

        threading.Thread(target=watch, daemon=True).start()
        state, text = probe.wait_result(240.0)
        done.set()
        closest = min(gaps) if gaps else float("nan")
        px, py = probe.pose()[:2]
        probe.say("outcome %s (%s); contacts %s; closest approach %.3f m; end (%.2f, %.2f), %.2f m from the goal",
                  state, text, probe.collided(), closest, px, py, math.hypot(px - goal[0], py - goal[1]))
        self.assertFalse(probe.collided(), f"contact with the obstacle (closest {closest:.3f} m)")
        self.assertGreater(closest, 0.0)
        self.assertEqual(state, "SUCCEEDED", text)
        self.assertTrue(alive("/move_base"))


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "obstacle_battery_test", ObstacleBattery)
