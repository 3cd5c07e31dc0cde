"""Maps and the closed loop shared by the auto-localiser's tests (test_auto_localizer.py,
test_localization_*.py).

The closed loop here is the library alone: a robot that moves exactly as commanded, a 57 deg
depth camera ray-cast on the map (0.45-4 m, NaN too near, +Inf beyond), and odometry that is the
truth seen from an unknown odom frame. The simulator battery (localization/battery.py) does the
same with the simulated Kinect, firmware and wheel odometry.
"""
import math

import numpy as np

from diffbot_base.geometry import compose, inverse
from diffbot_nav_py.grid import GridInfo, raycast
from diffbot_nav_py.localization.auto_localizer import RUNNING, AutoLocalizer, AutoLocalizerConfig
from diffbot_nav_py.mapio import OccupancyMap

RES = 0.05
FOV = np.linspace(-math.radians(28.5), math.radians(28.5), 60)


def canvas(w, h):
    info = GridInfo(RES, int(round(w / RES)), int(round(h / RES)), 0.0, 0.0)
    data = np.full(info.shape, 100, dtype=np.int8)
    xs, ys = info.cell_to_world(np.arange(info.width), np.arange(info.height))
    x, y = np.meshgrid(xs, ys)
    return info, data, x, y

def rect(data, x, y, x0, y0, x1, y1, value):
    data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = value

def room_with(*boxes):
    """A 6 x 4 m room (free 0.5..6.5 x 0.5..4.5 on a 7 x 5 m map) with solid boxes (x0, y0, x1, y1)."""
    info, data, x, y = canvas(7.0, 5.0)
    rect(data, x, y, 0.5, 0.5, 6.5, 4.5, 0)
    for box in boxes:
        rect(data, x, y, *box, 100)
    return OccupancyMap(data, info)

def asymmetric_room():
    """6 x 4 m room with a pillar off centre and a box in one corner."""
    return room_with((2.0, 3.0, 2.5, 3.5), (5.6, 0.5, 6.5, 1.2))

def symmetric_room():
    """A 6 x 4 m room with two pillars placed 180 deg symmetrically: every pose has a twin."""
    return room_with((2.0, 3.0, 2.5, 3.5), (4.5, 1.5, 5.0, 2.0))

def recess_hall():
    """The symmetric room (walls of solid mass 0.5 m thick) with one asymmetric feature: a recess
    1 m wide and 0.4 m deep in the north wall at x 4..5. From near the recess, the half-turn twin
    explains the recess's readings as lying 0.4 m deep inside the south wall's mass."""
    info, data, x, y = canvas(7.0, 5.0)
    rect(data, x, y, 0.5, 0.5, 6.5, 4.5, 0)
    for box in ((2.0, 3.0, 2.5, 3.5), (4.5, 1.5, 5.0, 2.0)):
        rect(data, x, y, *box, 100)
    rect(data, x, y, 4.0, 4.5, 5.0, 4.9, 0)
    return OccupancyMap(data, info)

def turn_scans(omap, pose, rng, steps=40):
    """A full turn on the spot at ``pose`` (odometry = truth): ``steps`` scans of the 57 deg camera."""
    out = []
    for k in range(steps):
        p = (pose[0], pose[1], pose[2] + k * 2.0 * math.pi / steps)
        out.append((p, FOV, scan(omap, p, rng)))
    return out

def twin_room_corridor():
    """Two identical 3 x 3 m rooms (same door, same box in the same corner) north of a 1.6 m
    corridor whose ends differ (west plain, east a bench): from inside a room both rooms look
    the same; only the corridor, through the door, tells them apart."""
    info, data, x, y = canvas(12.0, 6.0)
    rect(data, x, y, 0.5, 0.5, 11.5, 2.1, 0)                      # the corridor
    rect(data, x, y, 10.8, 0.5, 11.5, 1.1, 100)                   # bench at its east end
    for x0 in (1.5, 7.0):
        rect(data, x, y, x0, 2.3, x0 + 3.0, 5.3, 0)               # room
        rect(data, x, y, x0 + 1.0, 2.0, x0 + 2.0, 2.4, 0)         # door, 1 m
        rect(data, x, y, x0 + 2.3, 4.5, x0 + 3.0, 5.3, 100)       # cabinet in the NE corner
    return OccupancyMap(data, info)

def scan(omap, pose, rng):
    r = raycast(omap.occupied, omap.info, pose[0], pose[1], pose[2] + FOV, 4.0)
    r = r + rng.normal(0.0, 0.01, r.shape)
    r[r >= 3.99] = np.inf
    r[r < 0.45] = np.nan
    return r

def run(omap, start, config=AutoLocalizerConfig(), seconds=120.0, seed=0):
    """Closed loop: returns (localizer, truth at the end, odom at the end, the true path (N, 3))."""
    rng = np.random.default_rng(seed)
    odom_in_map = (1.3, -0.7, 0.9)                 # unknown to the localiser
    loc = AutoLocalizer(omap, config)
    truth = np.array(start, dtype=float)
    dt, t = 0.1, 0.0
    path = [truth]
    loc.start(t)
    while t < seconds and loc.status == RUNNING:
        odom = tuple(compose(inverse(odom_in_map), truth))
        loc.add_odom(t, odom)
        loc.add_scan(t, odom, FOV, scan(omap, truth, rng))
        v, w = loc.command(t)
        truth = np.array(compose(truth, (v * dt, 0.0, w * dt)))
        path.append(truth)
        t += dt
    return loc, truth, tuple(compose(inverse(odom_in_map), truth)), np.array(path)
