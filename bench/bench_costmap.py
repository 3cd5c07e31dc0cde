"""costmap benchmarks: the move_base costmap updates on a real map with a moving Kinect scan.

Input: maps/office_loop.yaml (400 x 320 cells at 0.05 m) as the global costmap's static map and
the thesis costmap parameters (src/diffbot_bringup/config/costmap_common_params.yaml with the
global and local namespaces); the robot drives 8 s at 0.3 m/s along the loop's lower corridor
while a 57 deg, 640-beam scan (range 0.45-4.0 m, +Inf beyond and -Inf below, as
depthimage_to_laserscan with use_inf), ray-cast from the map plus a person walking across,
arrives at 20 Hz. Each figure is the CPU time (time.process_time, the clock of bench/timing.py's
best_cpu_time) per costmap update, the scans' intake included, averaged over the drive, best
of 5 drives; and, of it, the inflation layer's. Ratios compare the update with its period
(global 2 Hz, local 5 Hz), and the same drive with the whole grid re-inflated at every update
(``incremental`` off: what every update did before 2026-12-25) with the incremental one.

``/usr/bin/python3 bench/bench_costmap.py --profile`` prints a cProfile of the drive instead.
"""
from __future__ import annotations

import pathlib
import sys
import time

import numpy as np
import yaml

from diffbot_nav_py import grid
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.mapio import load_map

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src/diffbot_bringup/config"
MAP = ROOT / "maps/office_loop.yaml"
SCAN_HZ = 20.0
BEAMS = 640
FOV = np.radians(57.0)
RANGE_MIN, RANGE_MAX = 0.45, 4.0
LASER_Z = 0.3
SPEED = 0.3                      # m/s
DRIVE_S = 8.0                    # s of driving per run


def _params(name: str) -> dict:
    common = yaml.safe_load((CONFIG / "costmap_common_params.yaml").read_text())
    own = yaml.safe_load((CONFIG / f"{name}_params.yaml").read_text())[name]
    return dict(common, **own)


def _world():
    """The map (OccupancyMap), its occupied cells (bool) and its GridInfo."""
    occ_map = load_map(str(MAP))
    occupied = occ_map.data >= 65
    info = occ_map.info
    return occ_map, occupied, info


def _pose(t: float):
    """A drive along the lower corridor of office_loop, weaving a little."""
    return 2.0 + SPEED * t, 0.3 + 0.15 * np.sin(0.8 * t), 0.12 * np.cos(0.8 * t)


def _scan(occupied, info, pose, t):
    """(ranges, angle_min, angle_increment) of the Kinect scan at pose; a person (0.35 m square)
    ahead walks across the corridor."""
    x, y, yaw = pose
    occ = occupied.copy()
    px, py = 4.5 + 0.1 * t, 0.2 + 0.5 * np.sin(1.3 * t)        # a person crossing
    c, r = info.world_to_cell(np.array([px]), np.array([py]))
    occ[max(int(r[0]) - 3, 0):int(r[0]) + 4, max(int(c[0]) - 3, 0):int(c[0]) + 4] = True
    angle_min = -FOV / 2
    inc = FOV / (BEAMS - 1)
    angles = yaw + angle_min + inc * np.arange(BEAMS)
    ranges = grid.raycast_from(occ, info, x, y, angles, RANGE_MAX + 1.0)
    ranges = np.where(ranges > RANGE_MAX, np.inf, ranges)
    ranges = np.where(ranges < RANGE_MIN, -np.inf, ranges)
    return ranges, angle_min, inc


def _feed(layer, src, ranges, angle_min, inc, pose, stamp):
    """A LaserScan into the obstacle layer as the adapter does (add_scan when the layer has it)."""
    x, y, yaw = pose
    m = np.eye(4)
    m[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    m[:3, 3] = [x, y, LASER_Z]
    if hasattr(layer, "add_scan"):
        layer.add_scan(src.name, ranges, angle_min, inc, RANGE_MIN, RANGE_MAX, m, stamp, stamp,
                       angle_max=angle_min + inc * (len(ranges) - 1))
        return
    from diffbot_nav_py.costmap.layers import scan_points
    pts2 = scan_points(ranges, angle_min, inc, RANGE_MIN, RANGE_MAX, src.inf_is_valid)
    pts = np.column_stack([pts2, np.zeros(len(pts2))])
    layer.add_observation(src.name, m[:3, 3], pts @ m[:3, :3].T + m[:3, 3], stamp, stamp)


def drive(name: str, scans, incremental: bool = True):
    """A fresh costmap ``name`` driven through the precomputed ``scans``; returns
    (costmap, CPU seconds spent in scan intake + updates, of them in the inflation layer, number
    of updates). ``incremental`` False re-inflates the whole grid at every update (as before
    2026-12-25)."""
    occ_map, _, _ = _world()
    params = _params(name)
    costmap, _ = build_costmap(params)
    inflation_cpu = [0.0]
    for layer in costmap.layers_of("inflation"):
        if hasattr(layer, "incremental"):
            layer.incremental = incremental
        inflate = layer.update_costs

        def timed(*args, _inflate=inflate, **kwargs):
            t0 = time.process_time()
            _inflate(*args, **kwargs)
            inflation_cpu[0] += time.process_time() - t0
        layer.update_costs = timed
    if costmap.layers_of("static"):
        costmap.set_static_map(occ_map.data, occ_map.info)
    layer = costmap.layers_of("obstacle")[0]
    src = layer.config.sources[0]
    period = 1.0 / costmap.config.update_frequency
    next_update = 0.0
    updates = 0
    cpu = 0.0
    for t, pose, (ranges, amin, inc) in scans:
        t0 = time.process_time()
        _feed(layer, src, ranges, amin, inc, pose, t)
        if t >= next_update:
            costmap.update_map(pose[0], pose[1], pose[2], t)
            updates += 1
            next_update += period
        cpu += time.process_time() - t0
    return costmap, cpu, inflation_cpu[0], updates


def scans():
    _, occupied, info = _world()
    out = []
    for k in range(int(DRIVE_S * SCAN_HZ)):
        t = k / SCAN_HZ
        pose = _pose(t)
        out.append((t, pose, _scan(occupied, info, pose, t)))
    return out


def _per_update_ms(name: str, seq, incremental: bool = True, repeats: int = 5):
    """(update, inflation) CPU ms per update, each the best of ``repeats`` drives."""
    best, best_inflation = float("inf"), float("inf")
    for _ in range(repeats):
        _, cpu, inflation, updates = drive(name, seq, incremental)
        best, best_inflation = min(best, cpu / updates), min(best_inflation, inflation / updates)
    return best * 1000.0, best_inflation * 1000.0


def rows():
    seq = scans()
    out = []
    for name, what, period in (("global_costmap", "global update, office_loop 400x320", 500.0),
                               ("local_costmap", "local update, rolling 200x200", 200.0)):
        full, full_inflation = _per_update_ms(name, seq, incremental=False)
        ms, inflation = _per_update_ms(name, seq)
        hz = 1000.0 / period
        out += [
            (f"costmap: {what}, 57 deg scan at 20 Hz, moving", ms, "ms CPU", period / ms,
             f"of the {hz:g} Hz update period"),
            (f"costmap: {what}, whole grid re-inflated (incremental off)", full, "ms CPU",
             full / ms, "full / incremental"),
            (f"costmap: {what}: its inflation layer, incremental", inflation, "ms CPU",
             full_inflation / inflation, "full re-inflation's time / this"),
        ]
    return out


if __name__ == "__main__":
    if "--profile" in sys.argv:
        import cProfile
        import pstats
        seq = scans()
        for name in ("global_costmap", "local_costmap"):
            prof = cProfile.Profile()
            prof.enable()
            drive(name, seq)
            prof.disable()
            print(f"==== {name}")
            pstats.Stats(prof).sort_stats("cumulative").print_stats(18)
    else:
        for row in rows():
            print(f"{row[0]:<75} {row[1]:10.2f} {row[2]:<6} {row[3]:8.1f}x  {row[4]}")
