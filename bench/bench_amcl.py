"""amcl filter throughput: time per filter update and CPU seconds over a replayed bag.

A filter update is what amcl does per accepted scan: motion model, laser model, resampling (KLD,
here pinned to N by min = max particles) and the pose estimate (clustering). The scans are the
rostest's Kinect-like scans (57 deg, 160 beams) in the test room; laser_max_beams picks 30/60.
The replay feeds the simulator bag tests/bags/amcl_test_room_kinect.bag (the test room, global
localisation: a turn on the spot, then a loop round the pillar; tests/record_bags.py) through
the node's per-scan work (scan message -> LaserData -> Localizer.process_scan,
amcl_bag_eval.run) with config/amcl.yaml, once as configured (KLD between 500 and 5000
particles) and once pinned at 5000 particles throughout; the bag is read before timing.
Times are CPU time of this process (best of several runs, bench/timing.py), so other users of a
shared machine inflate them less than wall time would. Ratios: the 33 ms a 30 Hz Kinect scan
stream allows per update, the project target (5000 particles x 30 beams in <= 5 ms), and for
the replays the bag's length over the CPU (> 1 = faster than real time). These are the
library's figures; the node's, against the C++ amcl's on the same bag and settings, are
bench/amcl_node_cpu.py's.
"""
from __future__ import annotations

import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

import amcl_bag_eval
import amcl_fixtures as F
from diffbot_nav_py.amcl.filter import ParticleFilter
from diffbot_nav_py.amcl.sensor import LaserModelParams, MapModel, prepare_scan
from timing import best_cpu_time

BAG = os.path.join(HERE, "..", "tests", "bags", "amcl_test_room_kinect.bag")
WORLD = os.path.join(HERE, "..", "maps", "test_room.yaml")
SCAN_BUDGET = 1.0 / 30.0          # [s] per scan at the Kinect's 30 Hz
TARGET = 5e-3                     # [s] issue 6: 5000 particles x 30 beams per update


def _update_time(n: int, beams: int, model: str, repeats: int, free_space_weight: float = 0.0) -> float:
    occupancy = F.room_map()
    mm = MapModel.from_map(occupancy, 2.0)
    params = LaserModelParams(model=model, max_beams=beams, free_space_weight=free_space_weight)
    pf = ParticleFilter(mm, params, np.random.default_rng(0),
                        min_particles=n, max_particles=n, odom_model="diff-corrected",
                        alphas=(0.05, 0.02, 0.02, 0.02, 0.0))
    pose = (3.0, 2.2, 0.3)
    pf.init_gaussian(pose, np.diag([0.3, 0.3, 0.1]))
    angles = F.kinect_angles()
    r = F.simulate_scan(occupancy, pose, angles, 5.0, np.random.default_rng(1), laser_offset=F.LASER_OFFSET)
    # beyond the 4 m range: NaN (a Kinect pixel with no return), or +Inf when the max-range
    # beams count (laser_free_space_weight: depthimage_to_laserscan's use_inf)
    r[r > 4.0] = np.inf if free_space_weight > 0 else np.nan
    scan = prepare_scan(r, angles, 0.45, 4.0, laser_pose=(F.LASER_OFFSET[0], 0.0, 0.0))

    def update():
        pf.motion_update((0.1, 0.01, 0.05), 0.3)
        pf.sensor_update(scan)
        pf.resample()
        pf.estimate()
    return best_cpu_time(update, repeats)


def _replay_bag(bag, repeats: int, **overrides):
    """(best CPU s, final position error [m], mean particle count) of replaying a read bag."""
    result = {}

    def replay():
        rows, _, counts = amcl_bag_eval.run(bag, WORLD, dict(seed=2, **overrides), global_loc=True)
        result["error"] = float(rows[-1, 1])
        result["particles"] = float(np.mean(counts))
    cpu = best_cpu_time(replay, repeats)
    return cpu, result["error"], result["particles"]


def rows():
    out = []
    for model, repeats in (("likelihood_field", 15), ("beam", 1)):
        for n in (500, 2000, 5000):
            for beams in (30, 60):
                t = _update_time(n, beams, model, repeats)
                if model == "likelihood_field" and n == 5000 and beams == 30:
                    out.append((f"amcl: {model} update, {n} particles x {beams} beams (target)", t * 1e3,
                                "ms/update", TARGET / t, "of the <= 5 ms target (>1 = met)"))
                out.append((f"amcl: {model} update, {n} particles x {beams} beams", t * 1e3,
                            "ms/update", SCAN_BUDGET / t, "of real time at 30 Hz scans"))
    for n in (500, 5000):
        t = _update_time(n, 30, "likelihood_field", 5, free_space_weight=3.0)
        out.append((f"amcl: likelihood_field + free space (laser_free_space_weight 3), {n} particles x 30 beams",
                    t * 1e3, "ms/update", SCAN_BUDGET / t, "of real time at 30 Hz scans"))
    bag = amcl_bag_eval.read_bag(BAG)
    length = bag[0][-1].header.stamp.to_sec() - bag[5]
    for label, repeats, overrides in (("config/amcl.yaml, KLD 500-5000 particles", 3, {}),
                                      ("pinned at 5000 particles", 2,
                                       {"min_particles": 5000, "max_particles": 5000})):
        cpu, error, mean_n = _replay_bag(bag, repeats, **overrides)
        out.append((f"amcl: CPU seconds over a replayed bag ({os.path.basename(BAG)}, "
                    f"{length:.0f} s, global localisation), {label} (mean {mean_n:.0f}; final error {error:.2f} m)", cpu,
                    "CPU s", length / cpu, "of real time (bag seconds / CPU seconds)"))
    return out


if __name__ == "__main__":
    for row in rows():
        print(row)
