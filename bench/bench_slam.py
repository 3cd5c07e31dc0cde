"""SLAM (slam_gmapping replacement) throughput: filter updates per second at 30 particles.

Scenario: the synthetic room of diffbot_nav_py.slam.synthetic, ray-cast scans along a loop with
noisy odometry; every scan is processed (linearUpdate = angularUpdate = 0) so the figure is the
cost of one full update (motion, scan matching of every particle, weights, resampling, map
registration). Ratios: against the update rate the robot needs at the thesis's top speeds with
gmapping's gating (max(0.15 m/s / linearUpdate 1 m, 0.25 rad/s / angularUpdate 0.5 rad) =
0.5 Hz), and against the Kinect's 30 Hz if every scan were processed. Plus the real-time factor
on a slice of the ACES CARMEN log and the memory of the particles' maps there.
"""
from __future__ import annotations

import os
import time

import numpy as np

from diffbot_nav_py.slam import GmappingConfig, GridSlam, Scan, laser_geometry
from diffbot_nav_py.slam.synthetic import loop_trajectory, noisy_odometry, room_world, simulate_scans

NEEDED_RATE = max(0.15 / 1.0, 0.25 / 0.5)   # Hz, processed scans at the thesis's top speeds
KINECT_RATE = 30.0
ACES = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "carmen",
                    "aces-corrected.log.gz")


def _updates_per_second(beams: int, fov: float, max_range: float, updates: int = 25) -> float:
    world = room_world()
    truth = loop_trajectory(0.1, 0.1)[: updates + 5]
    rng = np.random.default_rng(0)
    odom = noisy_odometry(truth, 0.02, 0.02, rng)
    geometry = laser_geometry((0.1, 0.0, 0.3), (0, 0, 0, 1), -fov / 2, fov / (beams - 1), beams)
    ranges = simulate_scans(world, truth, geometry.angles, max_range, (geometry.x, geometry.y), 0.01, rng)
    slam = GridSlam(GmappingConfig(seed=1, linearUpdate=0.0, angularUpdate=0.0, xmin=-2, ymin=-2,
                                   xmax=14, ymax=10))
    for k in range(5):   # warm-up: the first updates build the maps
        slam.process(Scan.from_geometry(geometry, ranges[k], k * 0.1), odom[k], 0.05, max_range)
    start = time.perf_counter()
    for k in range(5, len(truth)):
        slam.process(Scan.from_geometry(geometry, ranges[k], k * 0.1), odom[k], 0.05, max_range)
    return (len(truth) - 5) / (time.perf_counter() - start)


def _gated_scans_per_second(beams: int = 640, n: int = 300) -> float:
    """Scans that do not trigger an update (motion model only): the cost of the other 29 of 30."""
    geometry = laser_geometry((0, 0, 0), (0, 0, 0, 1), -0.5, 1.0 / (beams - 1), beams)
    slam = GridSlam(GmappingConfig(seed=1))
    ranges = np.full(beams, 2.0)
    slam.process(Scan.from_geometry(geometry, ranges, 0.0), [0, 0, 0], 0.0, 5.0)
    start = time.perf_counter()
    for k in range(1, n):
        slam.process(Scan.from_geometry(geometry, ranges, k / 30.0), [k * 1e-4, 0, 0], 0.0, 5.0)
    return (n - 1) / (time.perf_counter() - start)


def _carmen(scans: int = 60):
    from diffbot_nav_py.slam.carmen import read_carmen
    from diffbot_nav_py.slam.offline import carmen_frames, run
    lasers = read_carmen(ACES)[:scans]
    frames = carmen_frames(lasers, "pose", noise=0.05, seed=4, angles="gmapping", max_range=50.0)
    slam = GridSlam(GmappingConfig(seed=2, maxRange=49.9, maxUrange=20.0, xmin=-10, ymin=-10, xmax=10,
                                   ymax=10))
    stats = run(slam, frames)
    memory = (slam.maps.hits.nbytes + slam.maps.visits.nbytes) / 1e6
    return stats.real_time_factor, memory, slam.maps.hits.shape


def rows():
    kinect = _updates_per_second(640, np.radians(57), 5.0)
    kinect_160 = _updates_per_second(160, np.radians(57), 5.0)
    lidar = _updates_per_second(360, 2 * np.pi, 8.0)
    gated = _gated_scans_per_second()
    out = [
        ("slam: update, 30 particles, Kinect scan 640 beams", kinect, "updates/s", kinect / NEEDED_RATE,
         "of the 0.5 Hz needed at top speed"),
        ("slam: update, 30 particles, Kinect scan 160 beams", kinect_160, "updates/s",
         kinect_160 / NEEDED_RATE, "of the 0.5 Hz needed at top speed"),
        ("slam: update, 30 particles, 360-beam lidar, 8 m", lidar, "updates/s", lidar / NEEDED_RATE,
         "of the 0.5 Hz needed at top speed"),
        ("slam: update, Kinect 640 beams, vs every scan", kinect, "updates/s", kinect / KINECT_RATE,
         "of 30 Hz (every Kinect scan an update)"),
        ("slam: gated scan (motion model only), 640 beams", gated, "scans/s", gated / KINECT_RATE,
         "of the Kinect's 30 Hz"),
    ]
    if os.path.exists(ACES):
        rtf, memory, shape = _carmen()
        out.append(("slam: ACES CARMEN log, 60 scans, 30 particles", rtf, "x real time", rtf / 10.0,
                    "of the 10x real-time target"))
        out.append((f"slam: particle maps, ACES slice ({shape[1]}x{shape[2]} cells)", memory, "MB",
                    memory / shape[0], "MB per particle"))
    return out
