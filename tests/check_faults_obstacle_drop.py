#!/usr/bin/python3
"""Fault suite: an obstacle dropped 0.4 m in front of the moving robot (maps/test_room).

~radius [m]: 0.2 (a person, as in the thesis's experiment 3: close up it fills the Kinect's view,
the scan turns blind) or 0.05 (a post: it vanishes into the 0.45 m dead zone while the rest of
the view stays valid, so only the collision monitor's near memory keeps it).
~ahead [m]: the gap from the footprint's front to the obstacle's edge when it appears (0.4).
"""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from rosgraph_msgs.msg import Log
from visualization_msgs.msg import Marker

from diffbot_base.geometry import relative
from diffbot_nav_py.safety.collision_monitor import distance_to_polygon
from faults_nav import FOOTPRINT, NavProbe, alive

GOAL = (2.0, 0.0)


def marker(action, x=0.0, y=0.0, radius=0.2):
    m = Marker()
    m.header.frame_id = "map"
    m.header.stamp = rospy.Time.now()
    m.ns, m.id, m.type, m.action = "person", 0, Marker.CYLINDER, action
    m.pose.position.x, m.pose.position.y = x, y
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = 2 * radius
    m.scale.z = 1.7
    return m


class ObstacleDropFault(unittest.TestCase):
    def test_obstacle_dropped_in_front(self):
        probe = NavProbe("faults_obstacle_drop_test", clock="wall")
        RADIUS = float(rospy.get_param("~radius", 0.2))
        AHEAD = float(rospy.get_param("~ahead", 0.4))     # [m] footprint front to the obstacle's edge
        pub = rospy.Publisher("sim/obstacle", Marker, queue_size=2, latch=True)
        probe.wait_ready()
        t0 = time.time()
        probe.send_goal(*GOAL)
        # wait until the robot drives straight on towards the goal
        self.assertTrue(probe.wait_for(lambda: probe.moved_since(t0) > 0.2 and probe.pose()[3] > 0.1
                                       and abs(probe.pose()[4]) < 0.1, 120.0), "the robot never drove straight")
        x, y, yaw = probe.pose()[:3]
        ox = x + (FOOTPRINT[2][0] + AHEAD + RADIUS) * math.cos(yaw)
        oy = y + (FOOTPRINT[2][0] + AHEAD + RADIUS) * math.sin(yaw)
        gaps, gap_times = [], []
        done = threading.Event()

        def watch_gap():        # edge of the obstacle to the footprint, from the ground truth
            fp = np.array(FOOTPRINT)
            while not done.is_set():
                px, py, pyaw = probe.pose()[:3]
                local = relative((px, py, pyaw), (ox, oy, 0.0))[None, :2]
                gaps.append(float(distance_to_polygon(local, fp)[0]) - RADIUS)
                gap_times.append(time.time())
                time.sleep(0.02)

        pub.publish(marker(Marker.ADD, ox, oy, RADIUS))
        t_drop, stamp_drop = time.time(), rospy.Time.now().to_sec()
        threading.Thread(target=watch_gap, daemon=True).start()
        self.assertTrue(probe.wait_for(lambda: gaps, 5.0))
        self.assertGreater(gaps[0], AHEAD - 0.1)
        # the robot stops before contact and stays stopped while the person stands there
        self.assertTrue(probe.wait_for(lambda: abs(probe.pose()[3]) < 0.005, 60.0), "the robot did not stop")
        time.sleep(4.0)
        self.assertFalse(probe.collided(), "contact with the obstacle")
        self.assertGreater(min(gaps), 0.0)
        self.assertLess(min(gaps), AHEAD, "the robot never drove towards the obstacle")
        with probe.lock:
            states = [s for t, s in probe.monitor_states if t >= t_drop]
            history = [(round(t - t_drop, 2), s) for t, s in probe.monitor_states]
        # the monitor acted: stop (points in the stop zone / contact imminent), no_data (the
        # obstacle fills the view: blind scans), or it was slowing the robot (approach, slowdown)
        # while move_base's planner, which had marked the obstacle, stopped first
        # — or move_base (replanning at 1 Hz) turned away before the obstacle came within the
        # monitor's slowdown zone (footprint + 0.25 m); once inside it, the monitor must act on
        # every forward command it passes to the base. (The monitor judges commands: a robot that
        # was already told to stop and coasts into the zone gives it nothing to act on — seen once
        # in CI on a loaded machine: monitor "free", the robot at rest inside the zone, no contact.)
        acted = [s for s in states if s in ("stop", "no_data", "approach", "slowdown")]
        lines = [m.msg for m in probe.log_lines("/collision_monitor") if m.header.stamp.to_sec() >= stamp_drop and
                 any(k in m.msg for k in ("STOP", "NO_DATA", "approach", "slowdown"))]
        inside = [t for t, g in zip(list(gap_times), list(gaps)) if g < 0.25]
        # (0.3 s: a few scan periods, the latency from a scan to the command the monitor judged on it)
        forward = [c for c in probe.cmds_since(inside[0] + 0.3) if c[1] > 0.01] if inside else []
        if forward:
            self.assertTrue(acted, f"{len(forward)} forward command(s) reached the base inside the slowdown "
                            f"zone, collision monitor states after the drop: {states} (all: {history}); "
                            f"closest gap {min(gaps):.3f} m")
            self.assertTrue(lines, "no collision monitor log line about the obstacle")
        for node in ("/move_base", "/collision_monitor"):
            self.assertTrue(alive(node), node)
        min_gap = min(gaps)
        # the person walks away: the robot drives on and reaches its goal
        pub.publish(marker(Marker.DELETE))
        state, text = probe.wait_result(150.0)
        done.set()
        self.assertEqual(state, "SUCCEEDED", text)
        px, py = probe.pose()[:2]
        self.assertLess(math.hypot(px - GOAL[0], py - GOAL[1]), 0.5)   # amcl's error at a goal reaches 0.36-0.52 m (docs/faults-sensing.md)
        self.assertFalse(probe.collided())
        print(f"obstacle (radius {RADIUS} m) dropped {gaps[0]:.2f} m ahead; closest gap {min_gap:.3f} m; "
              f"monitor states {states[:8]} (all: {history[:12]}); forward commands inside the slowdown zone: "
              f"{len(forward)}")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "faults_obstacle_drop_test", ObstacleDropFault)
