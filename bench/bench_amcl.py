"""amcl filter throughput: time per filter update and CPU seconds over a replayed drive.

A filter update is what amcl does per accepted scan: motion model, laser model, resampling (KLD,
here pinned to N by min = max particles) and the pose estimate (clustering). The scans are the
rostest's Kinect-like scans (57 deg, 160 beams) in the test room; laser_max_beams picks 30/60.
Times are CPU time of this process (best of several runs), so other users of a shared machine
inflate them less than wall time would. Ratios: the 33 ms a 30 Hz Kinect scan stream allows per update, and the project targets
(5000 particles x 30 beams in <= 5 ms; less CPU than the C++ amcl's ~5 CPU-s per 238 s drive).
"""
from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "src", "diffbot_nav_py", "test"))

import amcl_fixtures as F  # noqa: E402
from diffbot_nav_py.amcl.config import AmclConfig  # noqa: E402
from diffbot_nav_py.amcl.filter import ParticleFilter  # noqa: E402
from diffbot_nav_py.amcl.localizer import Localizer  # noqa: E402
from diffbot_nav_py.amcl.sensor import LaserModelParams, MapModel, prepare_scan  # noqa: E402

SCAN_BUDGET = 1.0 / 30.0          # [s] per scan at the Kinect's 30 Hz
TARGET = 5e-3                     # [s] issue 6: 5000 particles x 30 beams per update
UPSTREAM_CPU_PER_S = 5.0 / 238.0  # C++ amcl: ~5 CPU-s over a 238 s drive at 5000 particles


def _update_time(n: int, beams: int, model: str, repeats: int) -> float:
    occupancy = F.room_map()
    mm = MapModel.from_map(occupancy, 2.0)
    pf = ParticleFilter(mm, LaserModelParams(model=model, max_beams=beams), np.random.default_rng(0),
                        min_particles=n, max_particles=n, odom_model="diff-corrected",
                        alphas=(0.05, 0.02, 0.02, 0.02, 0.0))
    pose = (3.0, 2.2, 0.3)
    pf.init_gaussian(pose, np.diag([0.3, 0.3, 0.1]))
    angles = F.kinect_angles()
    r = F.simulate_scan(occupancy, pose, angles, 5.0, np.random.default_rng(1), laser_offset=F.LASER_OFFSET)
    r[r > 4.0] = np.nan
    scan = prepare_scan(r, angles, 0.45, 4.0, laser_pose=(F.LASER_OFFSET[0], 0.0, 0.0))
    best = math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        pf.motion_update((0.1, 0.01, 0.05), 0.3)
        pf.sensor_update(scan)
        pf.resample()
        pf.estimate()
        best = min(best, time.process_time() - t0)
    return best


def _replay_cpu() -> tuple[float, float]:
    """CPU seconds and drive length of the global-localisation drive through the Localizer."""
    with open(os.path.join(HERE, "..", "src", "diffbot_bringup", "config", "amcl.yaml")) as f:
        params = yaml.safe_load(f)
    params["seed"] = 2
    cfg = AmclConfig(**params)
    drive = F.simulate_drive(F.SPIN_LOOP, seed=2, lead_in=2.0)
    loc = Localizer(cfg)
    loc.set_map(F.room_map())
    loc.global_localization()
    angles = F.kinect_angles()
    scans = [prepare_scan(drive["ranges"][k], angles, F.KINECT_RANGE[0], F.KINECT_RANGE[1],
                          cfg.laser_min_range, cfg.laser_max_range, (F.LASER_OFFSET[0], 0.0, 0.0))
             for k in range(len(drive["scan_index"]))]
    t0 = time.process_time()
    for k, i in enumerate(drive["scan_index"]):
        loc.process_scan(tuple(drive["odom"][i]), scans[k])
    return time.process_time() - t0, float(drive["t"][-1])


def rows():
    out = []
    for model, repeats in (("likelihood_field", 7), ("beam", 1)):
        for n in (500, 2000, 5000):
            for beams in (30, 60):
                t = _update_time(n, beams, model, repeats)
                if model == "likelihood_field" and n == 5000 and beams == 30:
                    out.append((f"amcl: {model} update, {n} particles x {beams} beams (target)", t * 1e3,
                                "ms/update", TARGET / t, "of the <= 5 ms target (>1 = met)"))
                out.append((f"amcl: {model} update, {n} particles x {beams} beams", t * 1e3,
                            "ms/update", SCAN_BUDGET / t, "of real time at 30 Hz scans"))
    cpu, length = _replay_cpu()
    out.append((f"amcl: global localisation drive, {length:.0f} s, max 5000 particles", cpu, "CPU s",
                UPSTREAM_CPU_PER_S / (cpu / length), "C++ amcl CPU per drive-second / ours"))
    return out


if __name__ == "__main__":
    for row in rows():
        print(row)
