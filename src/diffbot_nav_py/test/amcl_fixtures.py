"""Shared fixtures of the amcl tests: a hand-made, non-symmetric room and a ray-cast laser.

Used by the unit tests (test_amcl*.py), the interface rostests (rostest_amcl_*.py) and bench_amcl.py
(the update timings). No ROS.
"""
from __future__ import annotations

import math

import numpy as np

from diffbot_base.geometry import transform_points
from diffbot_nav_py.grid import GridInfo, raycast
from diffbot_nav_py.mapio import OccupancyMap

RESOLUTION = 0.05


def room_map(resolution: float = RESOLUTION) -> OccupancyMap:
    """A 10 m x 8 m room (origin (-1, -1)) with walls, an L-shaped block, pillars and boxes.

    Nothing in it is symmetric, so a wide scan fixes the pose uniquely. 0 free, 100 walls,
    -1 unknown for a 0.5 m band outside the walls.
    """
    w, h = int(round(11.0 / resolution)), int(round(9.0 / resolution))
    info = GridInfo(resolution, w, h, -1.5, -1.5)
    data = np.full((h, w), -1, dtype=np.int8)
    xs = info.origin_x + (np.arange(w) + 0.5) * resolution
    ys = info.origin_y + (np.arange(h) + 0.5) * resolution
    x, y = np.meshgrid(xs, ys)

    def box(x0, y0, x1, y1):
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    inside = box(-1.0, -1.0, 9.0, 7.0)
    data[inside] = 0
    walls = inside & ~box(-0.9, -0.9, 8.9, 6.9)
    data[walls] = 100
    data[box(2.0, 4.0, 4.5, 4.3) | box(4.2, 2.5, 4.5, 4.3)] = 100   # L-shaped block
    data[(x - 6.5) ** 2 + (y - 1.5) ** 2 <= 0.3 ** 2] = 100          # pillar
    data[box(0.5, 0.5, 1.3, 1.0)] = 100                              # box
    data[box(7.0, 5.0, 8.9, 5.2)] = 100                              # partition from the east wall
    for cx, cy, radius in ((3.0, 1.2, 0.2), (2.8, 6.3, 0.2), (6.6, 4.0, 0.25)):  # more pillars
        data[(x - cx) ** 2 + (y - cy) ** 2 <= radius ** 2] = 100
    data[box(5.0, -0.9, 5.6, 0.4) | box(-0.9, 4.5, 0.5, 5.2) | box(7.5, 2.5, 8.0, 3.2)] = 100  # boxes
    return OccupancyMap(data, info)


def simulate_scan(occupancy_map: OccupancyMap, pose, angles: np.ndarray, range_max: float,
                  rng: np.random.Generator | None = None, sigma: float = 0.01,
                  laser_offset=(0.0, 0.0)) -> np.ndarray:
    """Ranges [m] seen from a base pose (x, y, yaw) by a laser at laser_offset (no rotation).

    Ray cast in the occupied cells, plus half a cell: the simulated surfaces lie inside the
    occupied cells (about their centres), where a map built from scans puts them, rather than on
    their edges (which would bias every pose estimate away from the walls by half a cell).
    +inf where nothing is hit within range_max (REP-117); Gaussian noise sigma [m] when rng is
    given.
    """
    x, y, yaw = pose
    lx, ly = transform_points([laser_offset], pose)[0]
    r = raycast(occupancy_map.occupied, occupancy_map.info, lx, ly, yaw + angles, range_max)
    r = np.asarray(r, dtype=float)
    hit = r < range_max
    r[hit] += 0.5 * occupancy_map.info.resolution
    if rng is not None:
        r = r + sigma * rng.standard_normal(r.shape)
    r[r >= range_max - 1e-9] = np.inf
    return r


# --- a simulated drive: ground truth, noisy wheel odometry and Kinect-like scans -------------
KINECT_FOV = math.radians(57.0)
KINECT_BEAMS = 160
KINECT_RANGE = (0.45, 4.0)
LASER_OFFSET = (0.10, 0.0)          # camera_depth_frame in base_link [m]
SCAN_RATE = 10.0                    # [Hz]
ODOM_RATE = 20.0                    # [Hz]

# a loop through the room (start (1.0, 2.2) facing +x): (kind, amount) with amount in m or rad
LOOP = [("go", 4.5), ("turn", math.pi / 2), ("go", 3.3), ("turn", math.pi / 2), ("go", 4.0),
        ("turn", math.pi / 2), ("go", 1.5)]
LOOP_START = (1.0, 2.2, 0.0)
# global localisation: first a full turn on the spot (the Kinect sees one 57 degree slice at a
# time), then the loop
SPIN_LOOP = [("turn", 2 * math.pi)] + LOOP


def kinect_angles() -> np.ndarray:
    """Beam angles [rad] of the simulated Kinect scan, counter-clockwise, centred on 0."""
    return np.linspace(-KINECT_FOV / 2, KINECT_FOV / 2, KINECT_BEAMS)


def simulate_drive(segments=LOOP, start=LOOP_START, v=0.3, w=0.6, seed=0, kidnap=None,
                   lead_in=1.0, scale_error=(0.03, -0.04), noise=(0.02, 0.03)):
    """Drive ``segments`` at speed v [m/s] / w [rad/s]; returns a dict of arrays.

    t (T,) [s from 0] at ODOM_RATE; truth (T, 3) map poses; odom (T, 3) wheel odometry
    (starting at the origin, with systematic scale errors (translation, rotation) and random
    noise (fractions of each step)); scan_index: indices into t of the scans (SCAN_RATE);
    ranges (S, KINECT_BEAMS) with NaN outside the Kinect's range (as depthimage_to_laserscan).
    ``kidnap`` = (time [s], (dx, dy, dyaw)): the true pose jumps, odometry does not notice.
    The robot stands still for ``lead_in`` seconds at the start and at the end.
    """
    rng = np.random.default_rng(seed)
    dt = 1.0 / ODOM_RATE
    steps = [(0.0, 0.0)] * int(round(lead_in / dt))
    for kind, amount in segments:
        n = max(1, int(round(abs(amount) / ((v if kind == "go" else w) * dt))))
        per = amount / n
        steps += [(per, 0.0) if kind == "go" else (0.0, per)] * n
    steps += [(0.0, 0.0)] * int(round(lead_in / dt))
    truth = np.zeros((len(steps) + 1, 3))
    odom = np.zeros_like(truth)
    truth[0] = start
    for i, (ds, dyaw) in enumerate(steps):
        x, y, yaw = truth[i]
        truth[i + 1] = (x + ds * math.cos(yaw + dyaw / 2), y + ds * math.sin(yaw + dyaw / 2), yaw + dyaw)
        if kidnap is not None and abs((i + 1) * dt - kidnap[0]) < dt / 2:
            truth[i + 1] += kidnap[1]
        ods = ds * (1 + scale_error[0]) + abs(ds) * noise[0] * rng.standard_normal()
        ody = dyaw * (1 + scale_error[1]) + (abs(dyaw) + 0.1 * abs(ds)) * noise[1] * rng.standard_normal()
        ox, oy, oyaw = odom[i]
        odom[i + 1] = (ox + ods * math.cos(oyaw + ody / 2), oy + ods * math.sin(oyaw + ody / 2), oyaw + ody)
    truth[:, 2] = np.angle(np.exp(1j * truth[:, 2]))
    odom[:, 2] = np.angle(np.exp(1j * odom[:, 2]))
    t = np.arange(truth.shape[0]) * dt
    every = int(round(ODOM_RATE / SCAN_RATE))
    scan_index = np.arange(0, t.size, every)
    occupancy = room_map()
    angles = kinect_angles()
    ranges = np.empty((scan_index.size, angles.size))
    for k, i in enumerate(scan_index):
        r = simulate_scan(occupancy, truth[i], angles, KINECT_RANGE[1] + 1.0, rng, sigma=0.01,
                          laser_offset=LASER_OFFSET)
        r[(r > KINECT_RANGE[1]) | (r < KINECT_RANGE[0])] = np.nan
        ranges[k] = r
    return {"t": t, "truth": truth, "odom": odom, "scan_index": scan_index, "ranges": ranges}
