"""Simulator and Kinect path: time per frame against the Kinect's 30 Hz budget (33.3 ms).

- kinect_sim rendering (3-D ray casting of the lobby world with a person in view) at the
  default 160x120 and at the Kinect's full 640x480;
- depthimage_to_laserscan's conversion of a 640x480 frame (scan_height 1 and 10);
- the 360° lidar preset; one sim_world step (traction, slip, footprint collision check).
The ratio is the 30 Hz frame budget over the time per frame (> 1: keeps up on one core).
"""
from __future__ import annotations

import math
import os

import numpy as np

from diffbot_nav_py.depth_to_scan import DepthToScanConfig, depth_to_scan
from diffbot_nav_py.sim.render import DepthCamera, DepthCameraConfig, Lidar
from diffbot_nav_py.sim.robot import RobotConfig, SimulatedRobot
from diffbot_nav_py.sim.world import Obstacle, World

BUDGET = 1.0 / 30.0
LOBBY = os.path.join(os.path.dirname(__file__), "..", "maps", "lobby.yaml")
# optical frame of a camera at (1, 2.5, 0.375) looking along world +x
LOOK_X = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
ORIGIN = np.array([1.0, 2.5, 0.375])


from timing import best_time as _best  # bench/ is first on the path: the running script's own directory


def _world() -> World:
    world = World.load(LOBBY)
    world.add(Obstacle("person", "cylinder", 3.0, 2.2, size_x=0.4, height=1.7))
    return world


def rows():
    world = _world()
    out = []
    for w, h in ((160, 120), (640, 480)):
        cam = DepthCamera(DepthCameraConfig(width=w, height=h))
        t = _best(lambda: cam.render(world, LOOK_X, ORIGIN), 3 if w > 200 else 5)
        out.append((f"sim: kinect_sim render {w}x{h}", t * 1e3, "ms/frame", BUDGET / t,
                    "of the 30 Hz frame budget"))
    cam = DepthCamera(DepthCameraConfig(width=640, height=480))
    fx, fy, cx, cy = cam.config.intrinsics
    depth = cam.render(world, LOOK_X, ORIGIN)
    for scan_height in (1, 10):
        cfg = DepthToScanConfig(scan_height=scan_height, range_max=4.0, use_inf=True)
        t = _best(lambda: depth_to_scan(depth, fx, cx, cy, cfg), 20)
        out.append((f"sim: depth->scan 640x480, scan_height {scan_height}", t * 1e3, "ms/frame",
                    BUDGET / t, "of the 30 Hz frame budget"))
    lidar = Lidar()
    t = _best(lambda: lidar.scan(world, 1.0, 2.5, 0.435, 0.3), 10)
    out.append(("sim: lidar_sim 360 beams", t * 1e3, "ms/scan", BUDGET / t,
                "of a 30 Hz scan budget"))
    robot = SimulatedRobot(world, RobotConfig(slip=True))
    robot.reset((1.0, 2.5, 0.0))

    def steps():
        for i in range(100):
            robot.step(30.0 if i % 2 else -30.0, 30.0, 0.01)
    t = _best(steps, 5) / 100
    out.append(("sim: sim_world step (slip + collision check)", t * 1e6, "us/step", 0.01 / t,
                "of the 100 Hz step budget"))
    return out
